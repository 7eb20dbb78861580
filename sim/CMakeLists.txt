add_subdirectory(camera)
add_subdirectory(io)
