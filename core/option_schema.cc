#include "core/option_schema.h"

#include <algorithm>

#include "core/error.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {

namespace {

class SchemaWriter final : public OptionVisitor {
 public:
  explicit SchemaWriter(YAML::Emitter& out) : out_(out) {}

  void Field(const FieldSpec& spec, bool* value) override { Entry(spec, "bool", [&] { out_ << *value; }); }
  void Field(const FieldSpec& spec, int* value) override { Entry(spec, "int", [&] { out_ << *value; }); }
  void Field(const FieldSpec& spec, std::uint64_t* value) override {
    Entry(spec, "uint", [&] { out_ << *value; });
  }
  void Field(const FieldSpec& spec, double* value) override {
    Entry(spec, "double", [&] { out_ << YamlNumber(*value); });
  }
  void Field(const FieldSpec& spec, std::string* value) override {
    Entry(spec, "string", [&] { out_ << YAML::DoubleQuoted << *value; });
  }
  void Field(const FieldSpec& spec, std::filesystem::path* value) override {
    Entry(spec, "path", [&] { out_ << YAML::DoubleQuoted << value->string(); });
  }
  void Field(const FieldSpec& spec, std::vector<std::string>* value) override {
    Entry(spec, "strings", [&] {
      out_ << YAML::Flow << YAML::BeginSeq;
      for (const std::string& s : *value) out_ << YAML::DoubleQuoted << s;
      out_ << YAML::EndSeq;
    });
  }
  void Field(const FieldSpec& spec, std::vector<double>* value) override {
    Entry(spec, "doubles", [&] { EmitDoubles(value->data(), static_cast<int>(value->size())); });
  }
  void Field(const FieldSpec& spec, double* values, int size) override {
    Entry(spec, "vector", [&] { EmitDoubles(values, size); }, [&] { out_ << YAML::Key << "size" << YAML::Value << size; });
  }
  void Field(const FieldSpec& spec, const ChoiceField& choice) override {
    Entry(spec, "choice", [&] { out_ << YAML::DoubleQuoted << choice.get(); },
          [&] {
            out_ << YAML::Key << "choices" << YAML::Value << YAML::Flow << YAML::BeginSeq;
            for (const std::string& n : choice.names) out_ << YAML::DoubleQuoted << n;
            out_ << YAML::EndSeq;
          });
  }
  void Section(const FieldSpec& spec, const std::function<void()>& fields) override {
    out_ << YAML::BeginMap;
    out_ << YAML::Key << "key" << YAML::Value << spec.key;
    out_ << YAML::Key << "type" << YAML::Value << "section";
    out_ << YAML::Key << "help" << YAML::Value << YAML::DoubleQuoted << spec.help;
    out_ << YAML::Key << "fields" << YAML::Value << YAML::BeginSeq;
    fields();
    out_ << YAML::EndSeq << YAML::EndMap;
  }

 private:
  void EmitDoubles(const double* values, int size) {
    out_ << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < size; ++i) out_ << YamlNumber(values[i]);
    out_ << YAML::EndSeq;
  }
  void Entry(const FieldSpec& spec, const char* type, const std::function<void()>& emit_default,
             const std::function<void()>& extra = {}) {
    out_ << YAML::Flow << YAML::BeginMap;
    out_ << YAML::Key << "key" << YAML::Value << spec.key;
    out_ << YAML::Key << "type" << YAML::Value << type;
    if (extra) extra();
    out_ << YAML::Key << "default" << YAML::Value;
    emit_default();
    out_ << YAML::Key << "help" << YAML::Value << YAML::DoubleQuoted << spec.help;
    out_ << YAML::EndMap;
  }

  YAML::Emitter& out_;
};

}  // namespace

void EmitOptionSchema(YAML::Emitter& out, const std::function<void(OptionVisitor&)>& fields) {
  SchemaWriter writer(out);
  out << YAML::BeginSeq;
  fields(writer);
  out << YAML::EndSeq;
}

// One field of the schema with its value. Written by hand over a variant: each type's value has its
// own member, only the one of `type` is used.
struct SchemaOptions::Entry {
  std::string key;
  std::string type;
  std::string help;
  bool b = false;
  int i = 0;
  std::uint64_t u = 0;
  double d = 0;
  std::string s;
  std::filesystem::path p;
  std::vector<std::string> strings;
  std::vector<double> doubles;
  std::vector<std::string> choices;
  std::vector<std::shared_ptr<Entry>> fields;  // of a section
};

namespace {

using Entry = SchemaOptions::Entry;

std::shared_ptr<Entry> ReadEntry(const YAML::Node& node, const std::string& where) {
  if (!node.IsMap() || !node["key"] || !node["type"]) {
    ThrowInputError(where, "an options schema entry is not a mapping with `key` and `type`",
                    "The tool printed an unexpected --options-schema; rebuild (make build)");
  }
  auto e = std::make_shared<Entry>();
  e->key = node["key"].as<std::string>();
  e->type = node["type"].as<std::string>();
  if (node["help"]) e->help = node["help"].as<std::string>();
  const YAML::Node def = node["default"];
  const std::string& t = e->type;
  try {
    if (t == "bool") {
      e->b = def.as<bool>();
    } else if (t == "int") {
      e->i = def.as<int>();
    } else if (t == "uint") {
      e->u = def.as<std::uint64_t>();
    } else if (t == "double") {
      e->d = def.as<double>();
    } else if (t == "string" || t == "choice") {
      e->s = def.as<std::string>();
      if (t == "choice") e->choices = node["choices"].as<std::vector<std::string>>();
    } else if (t == "path") {
      e->p = def.as<std::string>();
    } else if (t == "strings") {
      e->strings = def.as<std::vector<std::string>>();
    } else if (t == "doubles" || t == "vector") {
      e->doubles = def.as<std::vector<double>>();
    } else if (t == "section") {
      for (const YAML::Node& child : node["fields"]) e->fields.push_back(ReadEntry(child, where));
    } else {
      ThrowInputError(where, "options schema field '" + e->key + "' has unknown type '" + t + "'",
                      "The tool and legtrack-run come from different builds; rebuild (make build)");
    }
  } catch (const YAML::Exception& ex) {
    ThrowInputError(where, "options schema field '" + e->key + "': " + ex.what(), "Rebuild (make build)");
  }
  return e;
}

void VisitEntry(Entry& e, OptionVisitor& visit) {
  const FieldSpec spec{e.key.c_str(), e.help};
  const std::string& t = e.type;
  if (t == "bool") {
    visit.Field(spec, &e.b);
  } else if (t == "int") {
    visit.Field(spec, &e.i);
  } else if (t == "uint") {
    visit.Field(spec, &e.u);
  } else if (t == "double") {
    visit.Field(spec, &e.d);
  } else if (t == "string") {
    visit.Field(spec, &e.s);
  } else if (t == "path") {
    visit.Field(spec, &e.p);
  } else if (t == "strings") {
    visit.Field(spec, &e.strings);
  } else if (t == "doubles") {
    visit.Field(spec, &e.doubles);
  } else if (t == "vector") {
    visit.Field(spec, e.doubles.data(), static_cast<int>(e.doubles.size()));
  } else if (t == "choice") {
    ChoiceField choice;
    choice.names = e.choices;
    Entry* entry = &e;
    choice.get = [entry] { return entry->s; };
    choice.set = [entry](const std::string& name, const std::string& where) {
      if (std::find(entry->choices.begin(), entry->choices.end(), name) == entry->choices.end()) {
        ThrowInputError(where, "unknown " + entry->key + " '" + name + "'", "Use one of: " + Join(entry->choices, ", "));
      }
      entry->s = name;
    };
    visit.Field(spec, choice);
  } else if (t == "section") {
    visit.Section(spec, [&] {
      for (const auto& child : e.fields) VisitEntry(*child, visit);
    });
  }
}

void CollectPaths(const Entry& e, const std::string& prefix, std::vector<std::string>* out) {
  if (e.type == "path") out->push_back(prefix + e.key);
  for (const auto& child : e.fields) CollectPaths(*child, prefix + e.key + ".", out);
}

}  // namespace

SchemaOptions SchemaOptions::FromSchema(const YAML::Node& schema, const std::string& where) {
  if (!schema.IsSequence()) {
    ThrowInputError(where, "the options schema is not a list of fields", "Rebuild (make build)");
  }
  SchemaOptions options;
  for (const YAML::Node& node : schema) options.entries_.push_back(ReadEntry(node, where));
  return options;
}

void SchemaOptions::Visit(OptionVisitor& visit) {
  for (const auto& e : entries_) VisitEntry(*e, visit);
}

std::vector<std::string> SchemaOptions::PathKeys() const {
  std::vector<std::string> keys;
  for (const auto& e : entries_) CollectPaths(*e, "", &keys);
  return keys;
}

}  // namespace legtrack
