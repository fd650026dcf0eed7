// The YAML side of declared option fields (core/option_fields.h): reading a stage's options from a
// mapping (a pipeline's stage section, a --config file) and writing the resolved options.
#pragma once

#include <yaml-cpp/yaml.h>

#include <functional>
#include <map>
#include <string>

#include "core/option_fields.h"
#include "core/yaml_io.h"

namespace legtrack {

// The mappings a read went through by dotted section name ("" the top), for errors found after the
// read (a Validate() that names a dotted field): FailAtField puts them at the field's position.
class OptionSections {
 public:
  void Add(const std::string& path, const YamlMap& map) { maps_.emplace(path, map); }
  // InputError at the YAML position of the first quoted dotted field in `message` ('rig.radius'),
  // or of its innermost section that was read, or of the top mapping.
  [[noreturn]] void FailAtField(const std::string& message) const;

 private:
  std::map<std::string, YamlMap> maps_;
};

// Reads the fields `fields` declares from `map`: a key that is absent keeps the field's value; a
// section is read from its nested mapping. Then Finish() on every mapping read: a key no field
// declares is an InputError listing the known keys. `sections` (optional) records the mappings,
// under `path` (the dotted name of `map`).
void ReadOptionFields(const YamlMap& map, const std::function<void(OptionVisitor&)>& fields,
                      OptionSections* sections = nullptr, const std::string& path = "");

// Emits the fields as `key: value` entries into the emitter's open mapping: numbers at full
// precision (YamlNumber), strings and paths plain where that reads back the same (quoted otherwise), lists in flow style, enums by name,
// sections as nested block mappings.
void EmitOptionFields(YAML::Emitter& out, const std::function<void(OptionVisitor&)>& fields);

// The same for an options struct with a VisitFields overload.
template <typename Options>
void ReadOptions(const YamlMap& map, Options* options, OptionSections* sections = nullptr,
                 const std::string& path = "") {
  ReadOptionFields(map, [&](OptionVisitor& visit) { VisitFields(*options, visit); }, sections, path);
}
template <typename Options>
void EmitOptions(YAML::Emitter& out, const Options& options) {
  EmitOptionFields(out, [&](OptionVisitor& visit) { VisitFields(const_cast<Options&>(options), visit); });
}

}  // namespace legtrack
