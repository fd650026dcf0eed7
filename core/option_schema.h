// A stage's declared option fields (core/option_fields.h) as data: every tool prints them with
// `--options-schema` (core/option_cli.h), and the pipeline runner, which links no stage, reads them back
// as a schema that stands in for the options struct. Read through the same YAML reader as the tool's
// own `--config` (core/option_yaml.h), a pipeline's options for a stage get the same checks and the
// same messages (unknown keys, wrong types, unknown names), at their place in the pipeline file, before
// any stage runs; written by the same writer, they are the resolved configuration passed to the tool.
//
// The schema document (YAML), one entry per field in declaration order:
//   - {key: prior_weight, type: double, default: 0.01, help: "..."}
//   - {key: cameras, type: strings, default: [], help: "..."}
//   - {key: pose, type: vector, size: 3, default: [0, 0, 0], help: "..."}
//   - {key: mode, type: choice, choices: [fast, full], default: fast, help: "..."}
//   - {key: filter, type: section, help: "...", fields: [...]}
// types: bool, int, uint, double, string, path, strings, doubles, vector, choice, section.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/option_fields.h"

namespace legtrack {

// Emits the fields as the schema's sequence of entries into the emitter (at a value position).
void EmitOptionSchema(YAML::Emitter& out, const std::function<void(OptionVisitor&)>& fields);

// Options described by a schema: holds a value per field (the schema's default until read) and
// visits them as the described struct's VisitFields would, so ReadOptionFields / EmitOptionFields
// (core/option_yaml.h) work on it as on the struct itself.
class SchemaOptions {
 public:
  // `schema`: the sequence EmitOptionSchema wrote; `where` names it in errors (the tool's name):
  // InputError for an entry that is not one.
  static SchemaOptions FromSchema(const YAML::Node& schema, const std::string& where);

  void Visit(OptionVisitor& visit);
  // The dotted keys of the fields of type path ("scaling.model"), for callers that treat them as
  // input files.
  std::vector<std::string> PathKeys() const;

  struct Entry;

 private:
  std::vector<std::shared_ptr<Entry>> entries_;
};

}  // namespace legtrack
