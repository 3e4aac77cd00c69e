# hal unit tests
