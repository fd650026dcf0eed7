// YAML reading with positions, and writing helpers.
//
// yaml-cpp 0.7 accepts duplicate keys silently and reports a missing key as "bad conversion" with no
// position. YamlFile::Load rejects duplicate keys (file:line:column of the second one); YamlMap reads
// one mapping, names file:line:column and the dotted key path in every error, and Finish() rejects
// keys nobody asked for (a misspelt option is an error, not a silently ignored line). Lines and columns
// are printed 1-based.
#pragma once

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/error.h"

namespace legtrack {

class YamlMap;

class YamlFile {
 public:
  // Parses a file; InputError on unreadable file, a file that is not text (a NUL or control byte,
  // invalid UTF-8: "this is not a text (YAML) file", with its line and offset), syntax error (with
  // position) or duplicate key. (core/yaml_kind.h tells the wrong kind of legtrack file.)
  static YamlFile Load(const std::filesystem::path& path);
  // Parses text; `name` stands for the file name in messages.
  static YamlFile Parse(const std::string& text, const std::string& name);

  const YAML::Node& root() const { return root_; }
  const std::string& name() const { return *name_; }
  // The root as a mapping reader (InputError if the document is not a mapping).
  YamlMap RootMap() const;

 private:
  YAML::Node root_;
  std::shared_ptr<const std::string> name_;
};

// Reader for one YAML mapping. Copies share the record of which keys were read.
class YamlMap {
 public:
  YamlMap(YAML::Node node, std::shared_ptr<const std::string> file, std::string key_path);

  bool Has(const std::string& key) const;
  // Required key of type T (double, int, bool, std::string, std::vector<double>,
  // std::vector<std::string>, std::vector<int>). InputError names the position and expected type.
  template <typename T>
  T Get(const std::string& key) const;
  // Optional key: `fallback` when absent; a present key of the wrong type is still an error.
  template <typename T>
  T GetOr(const std::string& key, const T& fallback) const {
    return Has(key) ? Get<T>(key) : fallback;
  }
  // A list of numbers of exactly `size` entries (size < 0: any length).
  std::vector<double> GetVector(const std::string& key, int size = -1) const;
  // Nested mapping, and a list of mappings.
  YamlMap Map(const std::string& key) const;
  std::vector<YamlMap> MapList(const std::string& key) const;
  // Keys of this mapping in file order (marks none as read).
  std::vector<std::string> Keys() const;

  // "file:line:col (key 'a.b.c')" for a key of this map (or the map itself for "").
  std::string Where(const std::string& key = "") const;
  // Throws InputError for the first key of this map that was never read, listing the known ones.
  void Finish() const;
  // Throws InputError at `key` with `problem` and `hint` (for checks such as "must be positive").
  [[noreturn]] void Fail(const std::string& key, const std::string& problem,
                         const std::string& hint = "") const;

  const YAML::Node& node() const { return node_; }
  const std::string& key_path() const { return key_path_; }

 private:
  YAML::Node Require(const std::string& key) const;
  template <typename T>
  T Convert(const YAML::Node& value, const std::string& key, const char* expected) const;

  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string key_path_;
  std::shared_ptr<std::set<std::string>> read_keys_;
};

template <> double YamlMap::Get<double>(const std::string& key) const;
template <> int YamlMap::Get<int>(const std::string& key) const;
template <> bool YamlMap::Get<bool>(const std::string& key) const;
template <> std::string YamlMap::Get<std::string>(const std::string& key) const;
template <> std::vector<double> YamlMap::Get<std::vector<double>>(const std::string& key) const;
template <> std::vector<std::string> YamlMap::Get<std::vector<std::string>>(const std::string& key) const;
template <> std::vector<int> YamlMap::Get<std::vector<int>>(const std::string& key) const;

// Shortest round-trip text of a double for YAML output (plain scalar).
std::string YamlNumber(double value);
// Emits a flow-style sequence of doubles at full precision.
void EmitNumberList(YAML::Emitter& out, const std::vector<double>& values);
// Writes an emitter's document atomically (with a trailing newline).
void WriteYamlAtomically(const std::filesystem::path& path, const YAML::Emitter& out);

}  // namespace legtrack
