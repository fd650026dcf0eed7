// A stage's options as one declared list of fields. Each options struct has a free function
//
//   void VisitFields(ConvertOptions& options, OptionVisitor& visit);
//
// that names every field once, with its YAML key, a one-line help text and (optionally) its
// command-line name, in the order a resolved configuration is written. One list then serves the
// readers and writers built on OptionVisitor: the YAML reader and writer (core/option_yaml.h) and
// the command-line flags (core/option_cli.h, included by mains only), so a stage's options read from
// a pipeline's YAML and from its command line alike, and its resolved configuration is written from
// the same list. Writers are given the options through a const_cast: a writing visitor never
// assigns.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/enum_names.h"

namespace legtrack {

// One field's names. `key`: its YAML key (snake_case, unique in its section). `help`: one line for
// `--help` (what it is, its unit; the default is shown from the value). `flag`: its command-line
// name: nullptr (default) = "--" + the key with '_' as '-', after the section's prefix; a name
// starting with "--" is taken as written; kNoFlag = read from YAML only. Of a section: nullptr = its
// fields' flags start with its key and '-' ("--filter-cutoff-hz"), "--" = they have no prefix, another
// name = that prefix, kNoFlag = none of them has a flag. A bool's flag takes no value and sets it
// true, or false when its name starts with '!' ("!--no-pictures"); a bool on by default without '!'
// takes a value ("--refine-edges false").
struct FieldSpec {
  const char* key;
  std::string help;
  const char* flag = nullptr;
};

// FieldSpec::flag of a field that has no command-line flag.
inline constexpr const char* kNoFlag = "";

// An enum field seen through its names (core/enum_names.h): the visitors read and write the name.
struct ChoiceField {
  std::vector<std::string> names;  // the valid names, for help texts
  std::function<std::string()> get;
  // Sets the value from a name; InputError at `where` for a name the table lacks.
  std::function<void(const std::string& name, const std::string& where)> set;
};

class OptionVisitor {
 public:
  virtual ~OptionVisitor() = default;
  virtual void Field(const FieldSpec& spec, bool* value) = 0;
  virtual void Field(const FieldSpec& spec, int* value) = 0;
  virtual void Field(const FieldSpec& spec, std::uint64_t* value) = 0;  // a whole number in [0, 2^53]
  virtual void Field(const FieldSpec& spec, double* value) = 0;
  virtual void Field(const FieldSpec& spec, std::string* value) = 0;
  virtual void Field(const FieldSpec& spec, std::filesystem::path* value) = 0;
  virtual void Field(const FieldSpec& spec, std::vector<std::string>* value) = 0;
  virtual void Field(const FieldSpec& spec, std::vector<double>* value) = 0;
  // Exactly `size` numbers stored at `values` (an Eigen vector's data(), a distortion's five).
  virtual void Field(const FieldSpec& spec, double* values, int size) = 0;
  virtual void Field(const FieldSpec& spec, const ChoiceField& choice) = 0;
  // A nested section (a YAML mapping; on the command line its flags are prefixed with the section's
  // flag name, or absent when spec.flag is kNoFlag). `fields` visits its fields with this visitor.
  virtual void Section(const FieldSpec& spec, const std::function<void()>& fields) = 0;
};

// An enum field by its name table.
template <typename Enum, std::size_t N>
void VisitChoice(OptionVisitor& visit, const FieldSpec& spec, Enum* value, const EnumName<Enum> (&table)[N],
                 const char* what) {
  ChoiceField choice;
  for (std::size_t i = 0; i < N; ++i) {
    bool first = true;
    for (std::size_t j = 0; j < i; ++j) first = first && !(table[j].value == table[i].value);
    if (first) choice.names.emplace_back(table[i].name);
  }
  choice.get = [value, &table] { return std::string(EnumToName(table, *value)); };
  choice.set = [value, &table, what](const std::string& name, const std::string& where) {
    *value = EnumFromName(table, name, where, what);
  };
  visit.Field(spec, choice);
}

// An enum field by its converters: `to_name(value)` and `from_name(name, where)` (the XToString /
// StringToX pair of core/enum_names.h), for an enum whose name table is private to its .cc file.
// `names`: the valid names for help texts (empty: none shown).
template <typename Enum, typename ToName, typename FromName>
void VisitChoice(OptionVisitor& visit, const FieldSpec& spec, Enum* value, ToName to_name, FromName from_name,
                 std::vector<std::string> names = {}) {
  ChoiceField choice;
  choice.names = std::move(names);
  choice.get = [value, to_name] { return std::string(to_name(*value)); };
  choice.set = [value, from_name](const std::string& name, const std::string& where) {
    *value = from_name(name, where);
  };
  visit.Field(spec, choice);
}

// The command-line name of a field: spec.flag when it starts with "--", else "--" + prefix + key with
// '_' as '-'; empty for kNoFlag.
std::string FlagName(const FieldSpec& spec, const std::string& prefix);

}  // namespace legtrack
