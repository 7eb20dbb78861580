add_subdirectory(camera)
add_subdirectory(imu)
add_subdirectory(io)
add_subdirectory(sequence)
