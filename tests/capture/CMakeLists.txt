legtrack_add_test(capture_test SOURCES trc_test.cc c3d_test.cc DEPS legtrack::capture)
