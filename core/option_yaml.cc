#include "core/option_yaml.h"

#include <cmath>
#include <vector>

#include "core/csv.h"
#include "core/text.h"

namespace legtrack {

std::string FlagName(const FieldSpec& spec, const std::string& prefix) {
  if (spec.flag != nullptr && std::string(spec.flag).empty()) return "";
  if (spec.flag != nullptr && std::string(spec.flag).rfind("--", 0) == 0) return spec.flag;
  std::string name = "--" + prefix + spec.key;
  for (size_t i = 2; i < name.size(); ++i) {
    if (name[i] == '_') name[i] = '-';
  }
  return name;
}

namespace {

class YamlFieldReader final : public OptionVisitor {
 public:
  YamlFieldReader(const YamlMap& map, OptionSections* sections, std::string path)
      : sections_(sections), path_(std::move(path)) {
    maps_.push_back(map);
  }

  void Field(const FieldSpec& spec, bool* value) override { Scalar(spec, value); }
  void Field(const FieldSpec& spec, int* value) override { Scalar(spec, value); }
  void Field(const FieldSpec& spec, double* value) override { Scalar(spec, value); }
  void Field(const FieldSpec& spec, std::string* value) override { Scalar(spec, value); }
  void Field(const FieldSpec& spec, std::vector<std::string>* value) override { Scalar(spec, value); }
  void Field(const FieldSpec& spec, std::uint64_t* value) override {
    if (!map().Has(spec.key)) return;
    const double v = map().Get<double>(spec.key);
    if (!(v >= 0) || v != std::floor(v) || v > 9.007199254740992e15) {
      map().Fail(spec.key, std::string(spec.key) + " must be a whole number in [0, 2^53], got " + FormatDouble(v));
    }
    *value = static_cast<std::uint64_t>(v);
  }
  void Field(const FieldSpec& spec, std::filesystem::path* value) override {
    if (map().Has(spec.key)) *value = map().Get<std::string>(spec.key);
  }
  void Field(const FieldSpec& spec, std::vector<double>* value) override {
    if (map().Has(spec.key)) *value = map().GetVector(spec.key);
  }
  void Field(const FieldSpec& spec, double* values, int size) override {
    if (!map().Has(spec.key)) return;
    const std::vector<double> v = map().GetVector(spec.key, size);
    for (int i = 0; i < size; ++i) values[i] = v[i];
  }
  void Field(const FieldSpec& spec, const ChoiceField& choice) override {
    if (map().Has(spec.key)) choice.set(map().Get<std::string>(spec.key), map().Where(spec.key));
  }
  void Section(const FieldSpec& spec, const std::function<void()>& fields) override {
    if (!map().Has(spec.key)) return;
    const YamlMap section = map().Map(spec.key);
    const std::string path = path_;
    path_ = path_.empty() ? spec.key : path_ + "." + spec.key;
    if (sections_ != nullptr) sections_->Add(path_, section);
    maps_.push_back(section);
    fields();
    section.Finish();
    maps_.pop_back();
    path_ = path;
  }

 private:
  const YamlMap& map() const { return maps_.back(); }
  template <typename T>
  void Scalar(const FieldSpec& spec, T* value) {
    if (map().Has(spec.key)) *value = map().Get<T>(spec.key);
  }

  std::vector<YamlMap> maps_;
  OptionSections* sections_;
  std::string path_;
};

class YamlFieldWriter final : public OptionVisitor {
 public:
  explicit YamlFieldWriter(YAML::Emitter& out) : out_(out) {}

  void Field(const FieldSpec& spec, bool* value) override { Key(spec) << *value; }
  void Field(const FieldSpec& spec, int* value) override { Key(spec) << *value; }
  void Field(const FieldSpec& spec, std::uint64_t* value) override {
    Key(spec) << static_cast<unsigned long long>(*value);
  }
  void Field(const FieldSpec& spec, double* value) override { Key(spec) << YamlNumber(*value); }
  // Strings and paths plain; yaml-cpp quotes the ones a plain scalar would not give back (empty,
  // "null"/"~", a leading special character, ": " or " #" inside). The readers take strings as
  // strings, so "true" or "1.5" come back unchanged either way.
  void Field(const FieldSpec& spec, std::string* value) override { Key(spec) << *value; }
  void Field(const FieldSpec& spec, std::filesystem::path* value) override {
    Key(spec) << value->string();
  }
  void Field(const FieldSpec& spec, std::vector<std::string>* value) override {
    Key(spec) << YAML::Flow << *value;
  }
  void Field(const FieldSpec& spec, std::vector<double>* value) override { EmitNumberList(Key(spec), *value); }
  void Field(const FieldSpec& spec, double* values, int size) override {
    EmitNumberList(Key(spec), std::vector<double>(values, values + size));
  }
  void Field(const FieldSpec& spec, const ChoiceField& choice) override { Key(spec) << choice.get(); }
  void Section(const FieldSpec& spec, const std::function<void()>& fields) override {
    Key(spec) << YAML::BeginMap;
    fields();
    out_ << YAML::EndMap;
  }

 private:
  YAML::Emitter& Key(const FieldSpec& spec) { return out_ << YAML::Key << spec.key << YAML::Value; }
  YAML::Emitter& out_;
};

// The dotted field quoted in a message: "scenario option 'rig.radius' = -1: ..." -> rig.radius.
std::string QuotedField(const std::string& message) {
  const size_t open = message.find('\'');
  if (open == std::string::npos) return "";
  const size_t close = message.find('\'', open + 1);
  return close == std::string::npos ? "" : message.substr(open + 1, close - open - 1);
}

}  // namespace

void OptionSections::FailAtField(const std::string& message) const {
  std::string section = QuotedField(message), key;
  while (true) {
    const size_t dot = section.rfind('.');
    key = dot == std::string::npos ? section : section.substr(dot + 1);
    section = dot == std::string::npos ? "" : section.substr(0, dot);
    const auto it = maps_.find(section);
    if (it != maps_.end()) {
      if (it->second.Has(key)) it->second.Fail(key, message);
      it->second.Fail("", message);
    }
    if (section.empty()) break;
  }
  const auto top = maps_.find("");
  if (top != maps_.end()) top->second.Fail("", message);
  ThrowInputError("options", message);
}

void ReadOptionFields(const YamlMap& map, const std::function<void(OptionVisitor&)>& fields,
                      OptionSections* sections, const std::string& path) {
  if (sections != nullptr) sections->Add(path, map);
  YamlFieldReader reader(map, sections, path);
  fields(reader);
  map.Finish();
}

void EmitOptionFields(YAML::Emitter& out, const std::function<void(OptionVisitor&)>& fields) {
  YamlFieldWriter writer(out);
  fields(writer);
}

}  // namespace legtrack
