# Tests mirror the library folders.
add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(sim)
