# rt unit tests
