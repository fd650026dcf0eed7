# Tests mirror the library folders.
add_subdirectory(core)
add_subdirectory(render)
add_subdirectory(calib)
add_subdirectory(model)
add_subdirectory(prior)
add_subdirectory(capture)
add_subdirectory(sim)
add_subdirectory(bad_input)
