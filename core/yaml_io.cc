#include "core/yaml_io.h"

#include <cstdio>
#include <map>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/text.h"

namespace legtrack {
namespace {

std::string Position(const std::string& file, const YAML::Mark& mark) {
  if (mark.line < 0) return file;
  return file + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

void CheckDuplicateKeys(const YAML::Node& node, const std::string& file) {
  if (node.IsMap()) {
    std::map<std::string, YAML::Mark> seen;
    for (const auto& kv : node) {
      const std::string key = kv.first.Scalar();
      const auto [it, inserted] = seen.emplace(key, kv.first.Mark());
      if (!inserted) {
        ThrowInputError(Position(file, kv.first.Mark()),
                        "duplicate key '" + key + "' (first at line " + std::to_string(it->second.line + 1) + ")",
                        "Keep one of them");
      }
      CheckDuplicateKeys(kv.second, file);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node) CheckDuplicateKeys(item, file);
  }
}

// Length of the UTF-8 sequence starting at text[i] (1 to 4), or 0 when it is not valid UTF-8.
size_t Utf8SequenceLength(const std::string& text, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char b = byte(i);
  size_t n = 0;
  if (b < 0x80) return 1;
  if (b >= 0xC2 && b <= 0xDF) n = 2;
  else if (b >= 0xE0 && b <= 0xEF) n = 3;
  else if (b >= 0xF0 && b <= 0xF4) n = 4;
  else return 0;
  if (i + n > text.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  }
  // Overlong forms, surrogates and code points beyond U+10FFFF.
  if (n == 3 && ((b == 0xE0 && byte(i + 1) < 0xA0) || (b == 0xED && byte(i + 1) > 0x9F))) return 0;
  if (n == 4 && ((b == 0xF0 && byte(i + 1) < 0x90) || (b == 0xF4 && byte(i + 1) > 0x8F))) return 0;
  return n;
}

// A file of binary bytes (an image, a video, a compressed or a UTF-16 file) given where a YAML file is
// expected: named before the YAML parser reports an "unknown escape character" in it.
void CheckTextFile(const std::string& text, const std::string& name) {
  int line = 1;
  for (size_t i = 0; i < text.size();) {
    const unsigned char b = static_cast<unsigned char>(text[i]);
    const size_t n = Utf8SequenceLength(text, i);
    const bool control = b < 0x20 && b != '\n' && b != '\r' && b != '\t';
    if (n == 0 || control || b == 0x7F) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", b);
      ThrowInputError(name + ":" + std::to_string(line),
                      std::string("this is not a text (YAML) file: byte ") + hex + " at offset " + std::to_string(i) +
                          (b == 0 ? " (a NUL byte)" : n == 0 ? " is not UTF-8 text" : " (a control character)"),
                      "Give the YAML file itself (a text file, UTF-8), not an image, video, archive or other binary file");
    }
    if (b == '\n') ++line;
    i += n;
  }
}

}  // namespace

YamlFile YamlFile::Load(const std::filesystem::path& path) {
  return Parse(ReadFileToString(path), path.string());
}

YamlFile YamlFile::Parse(const std::string& text, const std::string& name) {
  YamlFile file;
  file.name_ = std::make_shared<const std::string>(name);
  CheckTextFile(text, name);
  try {
    file.root_ = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    ThrowInputError(Position(name, e.mark), "YAML syntax error: " + e.msg);
  }
  CheckDuplicateKeys(file.root_, name);
  return file;
}

YamlMap YamlFile::RootMap() const {
  if (!root_.IsMap()) {
    ThrowInputError(*name_, "expected a YAML mapping (key: value lines) at the top level");
  }
  return YamlMap(root_, name_, "");
}

YamlMap::YamlMap(YAML::Node node, std::shared_ptr<const std::string> file, std::string key_path)
    : node_(std::move(node)),
      file_(std::move(file)),
      key_path_(std::move(key_path)),
      read_keys_(std::make_shared<std::set<std::string>>()) {}

bool YamlMap::Has(const std::string& key) const {
  read_keys_->insert(key);
  return static_cast<bool>(node_[key]);
}

std::string YamlMap::Where(const std::string& key) const {
  const std::string path = key_path_.empty() ? key : (key.empty() ? key_path_ : key_path_ + "." + key);
  YAML::Mark mark = node_.Mark();
  if (!key.empty()) {
    for (const auto& kv : node_) {
      if (kv.first.Scalar() == key) {
        mark = kv.first.Mark();
        break;
      }
    }
  }
  std::string where = Position(*file_, mark);
  if (!path.empty()) where += " (key '" + path + "')";
  return where;
}

void YamlMap::Fail(const std::string& key, const std::string& problem, const std::string& hint) const {
  ThrowInputError(Where(key), problem, hint);
}

YAML::Node YamlMap::Require(const std::string& key) const {
  read_keys_->insert(key);
  const YAML::Node value = node_[key];
  if (!value) {
    const std::string path = key_path_.empty() ? key : key_path_ + "." + key;
    ThrowInputError(Position(*file_, node_.Mark()) + (key_path_.empty() ? "" : " (in '" + key_path_ + "')"),
                    "missing key '" + path + "'", "Add it; see the documented format");
  }
  return value;
}

template <typename T>
T YamlMap::Convert(const YAML::Node& value, const std::string& key, const char* expected) const {
  try {
    if (!value.IsScalar()) throw YAML::BadConversion(value.Mark());
    return value.as<T>();
  } catch (const YAML::Exception&) {
    std::string got = value.IsScalar() ? "'" + value.Scalar() + "'" : (value.IsSequence() ? "a list" : "a mapping");
    ThrowInputError(Where(key), std::string("expected ") + expected + ", got " + got);
  }
}

template <>
double YamlMap::Get<double>(const std::string& key) const {
  const YAML::Node v = Require(key);
  double d = 0;
  if (!v.IsScalar() || !ParseDouble(v.Scalar(), &d)) {
    std::string got = v.IsScalar() ? "'" + v.Scalar() + "'" : (v.IsSequence() ? "a list" : "a mapping");
    ThrowInputError(Where(key), "expected a number, got " + got);
  }
  return d;
}
template <>
int YamlMap::Get<int>(const std::string& key) const {
  return Convert<int>(Require(key), key, "an integer");
}
template <>
bool YamlMap::Get<bool>(const std::string& key) const {
  return Convert<bool>(Require(key), key, "true or false");
}
template <>
std::string YamlMap::Get<std::string>(const std::string& key) const {
  return Convert<std::string>(Require(key), key, "a text value");
}
template <>
std::vector<double> YamlMap::Get<std::vector<double>>(const std::string& key) const {
  return GetVector(key, -1);
}
template <>
std::vector<std::string> YamlMap::Get<std::vector<std::string>>(const std::string& key) const {
  const YAML::Node v = Require(key);
  if (!v.IsSequence()) ThrowInputError(Where(key), "expected a list of names");
  std::vector<std::string> out;
  for (const auto& item : v) {
    if (!item.IsScalar()) ThrowInputError(Position(*file_, item.Mark()), "expected a name in the list '" + key + "'");
    out.push_back(item.Scalar());
  }
  return out;
}
template <>
std::vector<int> YamlMap::Get<std::vector<int>>(const std::string& key) const {
  const YAML::Node v = Require(key);
  if (!v.IsSequence()) ThrowInputError(Where(key), "expected a list of integers");
  std::vector<int> out;
  for (const auto& item : v) {
    try {
      out.push_back(item.as<int>());
    } catch (const YAML::Exception&) {
      ThrowInputError(Position(*file_, item.Mark()), "expected an integer in the list '" + key + "'");
    }
  }
  return out;
}

std::vector<double> YamlMap::GetVector(const std::string& key, int size) const {
  const YAML::Node v = Require(key);
  if (!v.IsSequence()) ThrowInputError(Where(key), "expected a list of numbers like [1, 2, 3]");
  std::vector<double> out;
  for (const auto& item : v) {
    double d = 0;
    if (!item.IsScalar() || !ParseDouble(item.Scalar(), &d)) {
      ThrowInputError(Position(*file_, item.Mark()) + " (key '" + key + "')",
                      "expected a number in the list, got '" + (item.IsScalar() ? item.Scalar() : "a nested value") + "'");
    }
    out.push_back(d);
  }
  if (size >= 0 && static_cast<int>(out.size()) != size) {
    ThrowInputError(Where(key), "expected " + std::to_string(size) + " numbers, found " + std::to_string(out.size()));
  }
  return out;
}

YamlMap YamlMap::Map(const std::string& key) const {
  const YAML::Node v = Require(key);
  if (!v.IsMap()) ThrowInputError(Where(key), "expected a mapping (indented key: value lines)");
  return YamlMap(v, file_, key_path_.empty() ? key : key_path_ + "." + key);
}

std::vector<YamlMap> YamlMap::MapList(const std::string& key) const {
  const YAML::Node v = Require(key);
  if (!v.IsSequence()) ThrowInputError(Where(key), "expected a list of mappings ('- key: value' items)");
  std::vector<YamlMap> out;
  int i = 0;
  for (const auto& item : v) {
    const std::string path = (key_path_.empty() ? key : key_path_ + "." + key) + "[" + std::to_string(i++) + "]";
    if (!item.IsMap()) ThrowInputError(Position(*file_, item.Mark()) + " (key '" + path + "')", "expected a mapping");
    out.emplace_back(item, file_, path);
  }
  return out;
}

std::vector<std::string> YamlMap::Keys() const {
  std::vector<std::string> keys;
  for (const auto& kv : node_) keys.push_back(kv.first.Scalar());
  return keys;
}

void YamlMap::Finish() const {
  for (const auto& kv : node_) {
    const std::string key = kv.first.Scalar();
    if (!read_keys_->count(key)) {
      const std::string known = Join(*read_keys_, ", ", [](const std::string& k) { return k; });
      const std::string path = key_path_.empty() ? key : key_path_ + "." + key;
      ThrowInputError(Position(*file_, kv.first.Mark()), "unknown key '" + path + "'",
                      known.empty() ? "Remove it" : "Known keys here: " + known);
    }
  }
}

std::string YamlNumber(double value) { return FormatDouble(value); }

void EmitNumberList(YAML::Emitter& out, const std::vector<double>& values) {
  out << YAML::Flow << YAML::BeginSeq;
  for (double v : values) out << YAML::Value << YamlNumber(v);
  out << YAML::EndSeq;
}

void WriteYamlAtomically(const std::filesystem::path& path, const YAML::Emitter& out) {
  if (!out.good()) {
    LEGTRACK_CHECK(false) << "YAML emitter error for " << path << ": " << out.GetLastError();
  }
  WriteFileAtomically(path, std::string(out.c_str()) + "\n");
}

}  // namespace legtrack
