# glTF scenes (tinygltf is included only here) and the built-in scenes.
palsim_add_library(palsim_scenes
  SOURCES scene.cpp texture.cpp gltf_loader.cpp gltf_accessor.cpp palvio_room.cpp
          palvio_room_geometry.cpp palvio_room_textures.cpp procedural_texture.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
