// Strict reading of a YAML mapping (yaml-cpp): every key must be consumed, every value must have
// the expected type. Errors name the file, the line and the dotted key ("seq.yaml:12: camera.spp:
// expected an integer, got 'four'"). Used by the sequence config loader.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "sim/sequence/config.h"

namespace palsim::sequence {

class StrictMap {
 public:
  /// `node` must be a mapping (or null = empty); `where` is the dotted path of the mapping ("" = top).
  StrictMap(const YAML::Node& node, std::string file, std::string where);

  bool has(const std::string& key) const;
  /// The raw node of a key (marked as used); null node if absent.
  YAML::Node raw(const std::string& key);
  /// A nested mapping (empty if absent).
  StrictMap map(const std::string& key);

  // Each reads the key if present (leaving *out untouched otherwise) and returns whether it was.
  bool get(const std::string& key, double* out);
  bool get(const std::string& key, int* out);
  bool get(const std::string& key, std::int64_t* out);
  bool get(const std::string& key, std::uint64_t* out);
  bool get(const std::string& key, bool* out);
  bool get(const std::string& key, std::string* out);
  bool get(const std::string& key, Eigen::Vector3d* out);
  bool get(const std::string& key, Eigen::Vector3f* out);
  /// A 3x3 matrix as 9 numbers (row-major) or 3 rows of 3.
  bool get(const std::string& key, Eigen::Matrix3d* out);
  /// A 4x4 matrix as 16 numbers (row-major, EuRoC's T_BS data) or 4 rows of 4.
  bool get(const std::string& key, Eigen::Matrix4d* out);

  /// Throws ConfigError listing the keys that were not consumed and the allowed ones.
  void finish(const std::vector<std::string>& allowed) const;

  /// "file:line: where.key" for error messages.
  std::string at(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  const std::string& file() const { return file_; }
  std::string path(const std::string& key) const { return where_.empty() ? key : where_ + "." + key; }

 private:
  std::vector<double> numbers(const std::string& key, const YAML::Node& n, std::size_t count);
  YAML::Node node_;
  std::string file_, where_;
  std::set<std::string> used_;
};

}  // namespace palsim::sequence
