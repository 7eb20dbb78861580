// Private to scenes/*.cpp: the conversion from a parsed tinygltf model to a Scene. Shared by the
// file loader and the built-in scene generator, so a built-in scene and its glTF file give the
// same Scene. Never include this from outside scenes/ (tinygltf stays inside this folder).
#pragma once

#include <tiny_gltf.h>

#include <string>
#include <vector>

#include "scenes/scene.h"

namespace palsim::scenes {

/// source: the file name (or "builtin:<name>") used in error messages. Images must be decoded
/// (tinygltf::Image::image filled); an image that is not is a missing texture (warning, base colour).
Scene sceneFromModel(const tinygltf::Model& model, const std::string& source, std::vector<std::string>* warnings);

}  // namespace palsim::scenes
