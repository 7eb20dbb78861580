// Scene helpers. An empty scene (no vertex at all) has bounds min = max = 0.
#include "scenes/scene.h"

#include <limits>

namespace palsim::scenes {
namespace {

bool hasVertices(const Scene& scene) {
  for (const Mesh& mesh : scene.meshes) {
    if (!mesh.positions.empty()) return true;
  }
  return false;
}

}  // namespace

size_t Scene::triangleCount() const {
  size_t n = 0;
  for (const Mesh& mesh : meshes) n += mesh.triangleCount();
  return n;
}

Eigen::Vector3f Scene::boundsMin() const {
  if (!hasVertices(*this)) return Eigen::Vector3f::Zero();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  for (const Mesh& mesh : meshes) {
    for (const Eigen::Vector3f& p : mesh.positions) lo = lo.cwiseMin(p);
  }
  return lo;
}

Eigen::Vector3f Scene::boundsMax() const {
  if (!hasVertices(*this)) return Eigen::Vector3f::Zero();
  Eigen::Vector3f hi = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
  for (const Mesh& mesh : meshes) {
    for (const Eigen::Vector3f& p : mesh.positions) hi = hi.cwiseMax(p);
  }
  return hi;
}

}  // namespace palsim::scenes
