# test support libraries
