// The command-line side of declared option fields (core/option_fields.h), for a tool's main only
// (it includes CLI11): one flag per field, named from its key, with its help and its default; the
// values given are kept as text and applied over options read elsewhere (defaults, a preset, a
// pipeline's YAML), each read exactly as the YAML reader reads that field, so a flag and a YAML key
// accept the same values and give the same errors, named by the flag.
//
//   ConvertOptions options;
//   OptionFlags flags(&app, options);       // before app.parse
//   app.parse(argc, argv);
//   flags.ApplyTo(&options);                 // after any YAML
#pragma once

#include <CLI/CLI.hpp>
#include <yaml-cpp/yaml.h>

#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/cli.h"
#include "core/option_fields.h"
#include "core/option_schema.h"
#include "core/option_yaml.h"
#include "core/csv.h"
#include "core/text.h"

namespace legtrack {

// Parses the command line into `app`. Returns the exit code when parsing ends the run (0 after
// --help or --version, kExitInputError after a mistake, CLI11's message printed), else nullopt:
//   if (const auto code = ParseCommandLine(app, argc, argv)) return *code;
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitInputError;
  }
  return std::nullopt;
}

class OptionFlags;

// `--options-schema` for a command with no option fields (its flags only); OptionFlags adds it
// itself.
inline void AddOptionSchemaFlag(CLI::App* app, const std::string& group = "Options");

class OptionFlags {
 public:
  // Adds the flags of every field of `defaults` that has one to `app`, under `group` in --help, and
  // `config_flag` (nullptr: none): a YAML file of the same fields, applied before the flags.
  template <typename Options>
  OptionFlags(CLI::App* app, const Options& defaults, const std::string& group = "Options",
              const char* config_flag = "--config")
      : given_(std::make_shared<std::vector<GivenValue>>()), config_(std::make_shared<std::string>()) {
    if (config_flag != nullptr) {
      app->add_option(config_flag, *config_,
                      "These options from a YAML file (the keys of a resolved configuration); flags given "
                      "as well override it")
          ->check(CLI::ExistingFile)
          ->group(group);
    }
    Adder adder(app, group, given_);
    VisitFields(const_cast<Options&>(defaults), adder);
    const Options* shown = &defaults;
    app->add_flag_callback(
           "--options-schema",
           [app, shown] {
             PrintOptionSchema(*app, [shown](OptionVisitor& visit) { VisitFields(const_cast<Options&>(*shown), visit); });
             throw CLI::Success();
           },
           "Print this command's options (every --config key with its type and default) and its "
           "command-line flags as YAML, and exit (read by legtrack-run)")
        ->trigger_on_parse()
        ->group(group);
  }

  // The document `--options-schema` prints (core/option_schema.h): the program's version, the option
  // fields, then every command-line option of `app` by name with the number of values it takes (-1:
  // any number).
  static void PrintOptionSchema(const CLI::App& app, const std::function<void(OptionVisitor&)>& fields) {
    YAML::Emitter out;
    out << YAML::BeginMap << YAML::Key << "legtrack_options_schema" << YAML::Value << 1;
    out << YAML::Key << "version" << YAML::Value << VersionString();  // what --version prints
    out << YAML::Key << "options" << YAML::Value;
    EmitOptionSchema(out, fields);
    out << YAML::Key << "flags" << YAML::Value << YAML::BeginSeq;
    for (const CLI::Option* option : app.get_options()) {
      std::string name;
      if (option->get_positional()) {
        name = option->get_name();
      } else if (!option->get_lnames().empty()) {
        name = "--" + option->get_lnames().front();
      } else if (!option->get_snames().empty()) {
        name = "-" + option->get_snames().front();
      }
      if (name.empty() || name == "--help" || name == "--options-schema") continue;
      const int most = option->get_items_expected_max();
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << name;
      out << YAML::Key << "values" << YAML::Value << (most >= CLI::detail::expected_max_vector_size ? -1 : most);
      if (option->get_positional()) out << YAML::Key << "positional" << YAML::Value << true;
      out << YAML::EndMap;
    }
    out << YAML::EndSeq << YAML::EndMap;
    std::cout << out.c_str() << std::endl;
  }

  // Whether the flag `name` ("--cutoff") was given.
  bool WasGiven(const std::string& name) const {
    for (const GivenValue& g : *given_) {
      if (g.flag == name && g.count > 0) return true;
    }
    return false;
  }

  // Applies the configuration file, then the flags given, over `options`, in the order the fields
  // are declared. InputError naming the file's position or the flag, and the field, for a value the
  // field's YAML reader refuses.
  template <typename Options>
  void ApplyTo(Options* options) const {
    if (!config_->empty()) ReadOptions(YamlFile::Load(*config_).RootMap(), options);
    for (const GivenValue& g : *given_) {
      if (g.count == 0) continue;
      YAML::Node root(YAML::NodeType::Map);
      YAML::Node node = root;
      for (size_t i = 0; i + 1 < g.path.size(); ++i) {
        node[g.path[i]] = YAML::Node(YAML::NodeType::Map);
        node.reset(node[g.path[i]]);  // rebinds (operator= would assign the content)
      }
      if (g.list) {
        YAML::Node list(YAML::NodeType::Sequence);
        for (const std::string& v : g.values) list.push_back(v);
        node[g.path.back()] = list;
      } else {
        node[g.path.back()] = g.values.back();
      }
      const YamlMap map(root, std::make_shared<const std::string>(g.flag), "");
      ReadOptions(map, options);
    }
  }

 private:
  struct GivenValue {
    std::string flag;
    std::vector<std::string> path;  // section keys, then the field's key
    bool list = false;
    std::vector<std::string> values;
    int count = 0;
  };

  class Adder final : public OptionVisitor {
   public:
    Adder(CLI::App* app, std::string group, std::shared_ptr<std::vector<GivenValue>> given)
        : app_(app), group_(std::move(group)), given_(std::move(given)) {}

    void Field(const FieldSpec& spec, bool* value) override {
      const std::string raw = FlagText(spec);
      if (raw.empty()) return;
      const bool negated = raw[0] == '!';
      if (!negated && *value) {  // on by default: a flag could only say so again, so it takes a value
        Value(spec, "true", "BOOL");
        return;
      }
      const std::string name = negated ? raw.substr(1) : raw;
      const size_t index = Add(spec, name, false);
      auto given = given_;
      app_->add_flag_function(
              name, [given, index, negated](std::int64_t) {
                (*given)[index].values = {negated ? "false" : "true"};
                ++(*given)[index].count;
              },
              Help(spec, ""))
          ->group(group_);
    }
    void Field(const FieldSpec& spec, int* value) override { Value(spec, std::to_string(*value), "INT"); }
    void Field(const FieldSpec& spec, std::uint64_t* value) override {
      Value(spec, std::to_string(*value), "UINT");
    }
    void Field(const FieldSpec& spec, double* value) override { Value(spec, FormatDouble(*value), "FLOAT"); }
    void Field(const FieldSpec& spec, std::string* value) override { Value(spec, *value, "TEXT"); }
    void Field(const FieldSpec& spec, std::filesystem::path* value) override {
      Value(spec, value->string(), "PATH");
    }
    void Field(const FieldSpec& spec, std::vector<std::string>* value) override {
      Value(spec, Join(*value, ","), "NAME,...", true);
    }
    void Field(const FieldSpec& spec, std::vector<double>* value) override {
      Value(spec, JoinNumbers(value->data(), static_cast<int>(value->size())), "X,...", true);
    }
    void Field(const FieldSpec& spec, double* values, int size) override {
      Value(spec, JoinNumbers(values, size), "X,...", true);
    }
    void Field(const FieldSpec& spec, const ChoiceField& choice) override {
      Value(spec, choice.get(), choice.names.empty() ? "NAME" : "{" + Join(choice.names, ",") + "}");
    }
    void Section(const FieldSpec& spec, const std::function<void()>& fields) override {
      if (spec.flag != nullptr && std::string(spec.flag).empty()) return;  // YAML only
      const std::string prefix = prefix_;
      path_.emplace_back(spec.key);
      if (spec.flag == nullptr) {
        prefix_ += std::string(spec.key) + "_";
      } else if (std::string(spec.flag) != "--") {
        prefix_ += std::string(spec.flag) + "_";
      }
      fields();
      prefix_ = prefix;
      path_.pop_back();
    }

   private:
    static std::string JoinNumbers(const double* values, int size) {
      std::vector<std::string> parts;
      for (int i = 0; i < size; ++i) parts.push_back(FormatDouble(values[i]));
      return Join(parts, ",");
    }
    // The flag as declared ("!--no-x" for a flag that sets a bool false), or "" for none.
    std::string FlagText(const FieldSpec& spec) const {
      if (spec.flag != nullptr && std::string(spec.flag).empty()) return "";
      if (spec.flag != nullptr && spec.flag[0] == '!') return spec.flag;
      return FlagName(spec, prefix_);
    }
    static std::string Help(const FieldSpec& spec, const std::string& suffix) {
      return std::string(spec.help) + suffix;
    }
    size_t Add(const FieldSpec& spec, const std::string& name, bool list) {
      GivenValue g;
      g.flag = name;
      g.path = path_;
      g.path.emplace_back(spec.key);
      g.list = list;
      given_->push_back(std::move(g));
      return given_->size() - 1;
    }
    void Value(const FieldSpec& spec, const std::string& default_text, const std::string& type, bool list = false) {
      const std::string name = FlagText(spec);
      if (name.empty()) return;
      const size_t index = Add(spec, name, list);
      auto given = given_;
      CLI::Option* option = app_->add_option(
          name,
          [given, index, list](const CLI::results_t& results) {
            GivenValue& g = (*given)[index];
            if (!list) g.values.clear();
            for (const std::string& r : results) g.values.push_back(r);
            ++g.count;
            return true;
          },
          spec.help);
      option->type_name(type)->default_str(default_text)->group(group_);
      if (list) {
        option->delimiter(',')->allow_extra_args(false)->type_size(1)->expected(1, CLI::detail::expected_max_vector_size);
      }
    }

    CLI::App* app_;
    std::string group_;
    std::shared_ptr<std::vector<GivenValue>> given_;
    std::vector<std::string> path_;
    std::string prefix_;
  };

  std::shared_ptr<std::vector<GivenValue>> given_;
  std::shared_ptr<std::string> config_;
};

inline void AddOptionSchemaFlag(CLI::App* app, const std::string& group) {
  app->add_flag_callback(
         "--options-schema",
         [app] {
           OptionFlags::PrintOptionSchema(*app, [](OptionVisitor&) {});
           throw CLI::Success();
         },
         "Print this command's command-line flags as YAML, and exit (read by legtrack-run)")
      ->trigger_on_parse()
      ->group(group);
}

}  // namespace legtrack
