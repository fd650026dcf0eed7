#include "pipelines/pipeline.h"

#include <algorithm>
#include <future>
#include <functional>
#include <memory>
#include <regex>
#include <set>

#include "core/error.h"
#include "core/option_schema.h"
#include "core/option_yaml.h"
#include "core/text.h"
#include "core/yaml_io.h"

namespace legtrack {

namespace fs = std::filesystem;

namespace {

std::string Position(const std::string& file, const YAML::Mark& mark) {
  if (mark.line < 0) return file;
  return file + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

// The stage as written, before its items are expanded.
struct StageSpec {
  std::string name;
  std::string where;
  std::string tool;
  std::string foreach;  // a set's name, or ""
  YAML::Node inputs, flags, options;
  std::vector<std::string> after;
};

struct SetItem {
  std::string name;
  YAML::Node node;  // a mapping: variables, and `options` / `inputs` / `flags` overrides
};

// The problems found so far; every one is reported together.
class Problems {
 public:
  void Add(const std::string& message) {  // once: the items of one stage repeat its problems
    if (std::find(messages_.begin(), messages_.end(), message) == messages_.end()) messages_.push_back(message);
  }
  // Runs `step`, keeping its InputError as a problem; false when it failed.
  bool Try(const std::function<void()>& step) {
    try {
      step();
      return true;
    } catch (const InputError& e) {
      Add(e.what());
      return false;
    }
  }
  void ThrowIfAny(const std::string& file) const {
    if (messages_.empty()) return;
    std::string text = CountOf(messages_.size(), "problem") + " in " + file + ", nothing was run:";
    for (const std::string& m : messages_) text += "\n  " + m;
    throw InputError(text);
  }

 private:
  std::vector<std::string> messages_;
};

// Mapping `over` merged over `base` (mappings key by key, anything else replaced); nodes are shared,
// so their positions stay.
YAML::Node Merge(const YAML::Node& base, const YAML::Node& over) {
  if (!over) return base;
  if (!base || !base.IsMap() || !over.IsMap()) return over;
  YAML::Node out(YAML::NodeType::Map);
  for (const auto& kv : base) {
    const std::string key = kv.first.Scalar();
    bool overridden = false;
    for (const auto& o : over) {
      if (o.first.Scalar() == key) {
        out.force_insert(o.first, Merge(kv.second, o.second));
        overridden = true;
        break;
      }
    }
    if (!overridden) out.force_insert(kv.first, kv.second);
  }
  for (const auto& o : over) {
    bool present = false;
    for (const auto& kv : base) present = present || kv.first.Scalar() == o.first.Scalar();
    if (!present) out.force_insert(o.first, o.second);
  }
  return out;
}

// `node` with `transform` applied to every scalar (a new scalar where it changes the text; keys and
// unchanged values keep their nodes and positions).
YAML::Node MapScalars(const YAML::Node& node, const std::function<std::string(const std::string&)>& transform) {
  if (!node) return node;
  if (node.IsScalar()) {
    const std::string text = transform(node.Scalar());
    return text == node.Scalar() ? node : YAML::Node(text);
  }
  if (node.IsSequence()) {
    YAML::Node out(YAML::NodeType::Sequence);
    for (const YAML::Node& item : node) out.push_back(MapScalars(item, transform));
    return out;
  }
  if (node.IsMap()) {
    YAML::Node out(YAML::NodeType::Map);
    for (const auto& kv : node) out.force_insert(kv.first, MapScalars(kv.second, transform));
    return out;
  }
  return node;
}

class PipelineReader {
 public:
  PipelineReader(const fs::path& file, const fs::path& bin) : file_(fs::absolute(file).lexically_normal()), bin_(bin) {}

  Pipeline Read() {
    const YamlFile doc = YamlFile::Load(file_);
    const YamlMap root = doc.RootMap();
    name_ = std::make_shared<const std::string>(file_.string());
    pipeline_.file = file_;
    // Unknown keys first, before a required one is missed: a misspelt "stage:" says so.
    for (const char* key : {"legtrack_pipeline", "name", "description", "sets", "stages"}) root.Has(key);
    problems_.Try([&] { root.Finish(); });
    problems_.ThrowIfAny(file_.string());
    ReadHeader(root);
    ReadSets(root);
    ReadStages(root);
    root.Finish();
    problems_.ThrowIfAny(file_.string());
    LoadSchemas();
    problems_.ThrowIfAny(file_.string());
    ExpandInstances();
    problems_.ThrowIfAny(file_.string());
    Order();
    problems_.ThrowIfAny(file_.string());
    return std::move(pipeline_);
  }

 private:
  void ReadHeader(const YamlMap& root) {
    const int version = root.Get<int>("legtrack_pipeline");
    if (version != 1) root.Fail("legtrack_pipeline", "this is a version " + std::to_string(version) + " pipeline", "This legtrack-run reads version 1");
    pipeline_.name = root.Get<std::string>("name");
    if (pipeline_.name.empty() || pipeline_.name.find('/') != std::string::npos) {
      root.Fail("name", "the pipeline's name must be a non-empty name without '/'");
    }
    pipeline_.description = root.GetOr<std::string>("description", "");
  }

  void ReadSets(const YamlMap& root) {
    if (!root.Has("sets")) return;
    const YamlMap sets = root.Map("sets");
    for (const std::string& set : sets.Keys()) {
      problems_.Try([&] {
        const YamlMap items = sets.Map(set);
        std::vector<SetItem>& list = sets_[set];
        for (const std::string& item : items.Keys()) {
          CheckName(items, item, "item");
          list.push_back({item, items.Map(item).node()});  // a mapping, possibly empty
        }
        if (list.empty()) sets.Fail(set, "the set '" + set + "' has no items");
      });
    }
    sets.Finish();
  }

  static void CheckName(const YamlMap& map, const std::string& name, const char* what) {
    static const std::regex valid("[A-Za-z0-9_][A-Za-z0-9_-]*");
    if (!std::regex_match(name, valid)) {
      map.Fail(name, std::string("the ") + what + " name '" + name + "' has other characters than letters, digits, '_' and '-'");
    }
  }

  void ReadStages(const YamlMap& root) {
    const YamlMap stages = root.Map("stages");
    for (const std::string& name : stages.Keys()) {
      problems_.Try([&] {
        CheckName(stages, name, "stage");
        if (name == "report") stages.Fail(name, "'report' is the run's report folder", "Name the stage otherwise");
        specs_.push_back(ReadStage(stages.Map(name), name, stages.Where(name)));
      });
    }
    if (stages.Keys().empty()) root.Fail("stages", "the pipeline has no stages");
  }

  StageSpec ReadStage(const YamlMap& map, const std::string& name, const std::string& where) {
    StageSpec spec;
    spec.name = name;
    spec.where = where;
    spec.tool = map.Get<std::string>("tool");
    if (FindStageTool(spec.tool) == nullptr) {
      std::vector<std::string> names;
      for (const StageTool& t : StageTools()) names.push_back(t.name);
      map.Fail("tool", "unknown tool '" + spec.tool + "'", "Use one of: " + Join(names, ", "));
    }
    spec.foreach = map.GetOr<std::string>("foreach", "");
    if (!spec.foreach.empty() && sets_.count(spec.foreach) == 0) {
      map.Fail("foreach", "no set named '" + spec.foreach + "'", "Declare it under `sets:`");
    }
    map.GetOr<std::string>("description", "");
    if (map.Has("after")) spec.after = map.Get<std::vector<std::string>>("after");
    for (auto [key, section] : {std::pair{"inputs", &spec.inputs}, {"flags", &spec.flags}, {"options", &spec.options}}) {
      if (map.Has(key)) section->reset(map.Map(key).node());  // Map() checks it is a mapping
    }
    map.Finish();
    return spec;
  }

  // Every program asked for its schema at once (each a child process that mostly waits on loading
  // its libraries), then the answers taken in the file's order, problems reported there.
  void LoadSchemas() {
    std::vector<std::string> tools;
    for (const StageSpec& spec : specs_) {
      if (pipeline_.schemas.count(spec.tool) == 0 && std::find(tools.begin(), tools.end(), spec.tool) == tools.end()) {
        tools.push_back(spec.tool);
      }
    }
    std::vector<std::future<ToolSchema>> answers;
    for (const std::string& tool : tools) {
      answers.push_back(std::async(std::launch::async, [this, tool] { return LoadToolSchema(bin_, *FindStageTool(tool)); }));
    }
    for (size_t i = 0; i < tools.size(); ++i) {
      problems_.Try([&] { pipeline_.schemas.emplace(tools[i], answers[i].get()); });
    }
  }

  const StageSpec* Spec(const std::string& name) const {
    for (const StageSpec& s : specs_) {
      if (s.name == name) return &s;
    }
    return nullptr;
  }

  std::vector<std::string> InstancesOf(const StageSpec& spec) const {
    if (spec.foreach.empty()) return {spec.name};
    std::vector<std::string> out;
    for (const SetItem& item : sets_.at(spec.foreach)) out.push_back(spec.name + "." + item.name);
    return out;
  }

  void ExpandInstances() {
    for (const StageSpec& spec : specs_) {
      if (spec.foreach.empty()) {
        problems_.Try([&] { pipeline_.stages.push_back(Plan(spec, nullptr)); });
        continue;
      }
      for (const SetItem& item : sets_.at(spec.foreach)) {
        problems_.Try([&] { pipeline_.stages.push_back(Plan(spec, &item)); });
      }
    }
  }

  // The item's variables replaced in a text: ${item} and ${item.KEY}.
  static std::string SubstituteItem(const std::string& text, const SetItem* item, const std::string& where) {
    if (text.find("${item") == std::string::npos) return text;
    static const std::regex ref(R"(\$\{item(\.([A-Za-z0-9_-]+))?\})");
    std::string out;
    std::sregex_iterator it(text.begin(), text.end(), ref), end;
    size_t last = 0;
    for (; it != end; ++it) {
      out += text.substr(last, it->position() - last);
      last = it->position() + it->length();
      if (item == nullptr) ThrowInputError(where, "'" + text + "' uses ${item} in a stage without `foreach`");
      if (!(*it)[2].matched) {
        out += item->name;
        continue;
      }
      const std::string key = (*it)[2].str();
      const YAML::Node value = item->node[key];
      if (!value || !value.IsScalar()) {
        ThrowInputError(where, "'" + text + "': the item '" + item->name + "' has no value '" + key + "'",
                        "Give it in the set's item");
      }
      out += value.Scalar();
    }
    return out + text.substr(last);
  }

  PlannedStage Plan(const StageSpec& spec, const SetItem* item) {
    PlannedStage stage;
    stage.stage = spec.name;
    stage.item = item ? item->name : "";
    stage.name = item ? spec.name + "." + item->name : spec.name;
    stage.tool = FindStageTool(spec.tool);
    stage.schema = &pipeline_.schemas.at(spec.tool);
    stage.where = spec.where;
    const std::string at = spec.where;
    auto section = [&](const YAML::Node& node, const char* key) {
      YAML::Node merged = item ? Merge(node, item->node[key]) : node;
      return MapScalars(merged, [&](const std::string& s) { return SubstituteItem(s, item, at); });
    };
    if (item) {
      for (const auto& kv : item->node) {
        const std::string key = kv.first.Scalar();
        if ((key == "options" || key == "inputs" || key == "flags") && !kv.second.IsMap()) {
          ThrowInputError(Position(*name_, kv.first.Mark()), "the item's '" + key + "' must be a mapping");
        }
      }
    }
    PlanInputs(spec, section(spec.inputs, "inputs"), &stage);
    PlanFlags(section(spec.flags, "flags"), &stage);
    PlanOptions(spec, section(spec.options, "options"), &stage);
    std::set<std::string> waits;
    for (const StageInput& in : stage.inputs) {
      if (!in.producer.empty()) waits.insert(in.producer);
    }
    for (const std::string& a : spec.after) {
      const StageSpec* other = Spec(a);
      if (other == nullptr) ThrowInputError(at, "`after` names no stage '" + a + "'");
      for (const std::string& i : InstancesOf(*other)) waits.insert(i);
    }
    waits.erase(stage.name);
    stage.waits_for.assign(waits.begin(), waits.end());
    return stage;
  }

  // One value of `inputs` (or a path option): a file from outside, or a stage's output. `label=`
  // before the path is kept ("prior=${track.prior}"). In a list, ${stage} of a stage run for a set
  // the consumer does not share gives every item's.
  std::vector<StageInput> ResolvePath(const std::string& raw, const std::string& name, const std::string& where,
                                      const PlannedStage& consumer, bool list) {
    static const std::regex label_re(R"(^([A-Za-z0-9_.-]+)=(.*)$)");
    std::smatch m;
    std::string label, text = raw;
    if (std::regex_match(raw, m, label_re)) {
      label = m[1].str() + "=";
      text = m[2].str();
    }
    if (text.empty()) ThrowInputError(where, "an empty path for " + name);
    static const std::regex ref_re(R"(^\$\{([A-Za-z0-9_-]+)(\.([A-Za-z0-9_-]+))?\}(.*)$)");
    if (!std::regex_match(text, m, ref_re)) {
      if (text.find("${") != std::string::npos) {
        ThrowInputError(where, "'" + raw + "': a stage's output is written ${stage}/path, at the start of the path");
      }
      fs::path path = text;
      if (path.is_relative()) path = file_.parent_path() / path;
      path = path.lexically_normal();
      if (!fs::exists(path)) {
        ThrowInputError(where, "the input " + path.string() + " (" + name + ") does not exist",
                        "Correct the path (relative paths are relative to the pipeline file), or name a stage's output as ${stage}/path");
      }
      return {{name, path.string(), "", where, label}};
    }
    const std::string stage_name = m[1].str();
    const std::string sub = m[4].str();
    const StageSpec* producer = Spec(stage_name);
    if (producer == nullptr) {
      std::vector<std::string> names;
      for (const StageSpec& s : specs_) names.push_back(s.name);
      ThrowInputError(where, "'" + raw + "': no stage named '" + stage_name + "' produces it", "Stages: " + Join(names, ", "));
    }
    if (!sub.empty() && sub[0] != '/') ThrowInputError(where, "'" + raw + "': expected '/' after the stage's name");
    const StageTool& tool = *FindStageTool(producer->tool);
    const std::string first = sub.size() > 1 ? fs::path(sub.substr(1)).begin()->string() : "";
    if (!first.empty() && !ToolWrites(tool, first)) {
      ThrowInputError(where, "'" + raw + "': stage '" + stage_name + "' (legtrack-" + tool.name + ") does not write '" + first + "'",
                      tool.writes.empty() ? "It writes its log only" : "It writes: " + Join(tool.writes, ", "));
    }
    std::vector<std::string> instances;
    if (m[3].matched) {
      const std::string instance = stage_name + "." + m[3].str();
      const std::vector<std::string> all = InstancesOf(*producer);
      if (std::find(all.begin(), all.end(), instance) == all.end()) {
        ThrowInputError(where, "'" + raw + "': stage '" + stage_name + "' has no item '" + m[3].str() + "'",
                        "Its instances: " + Join(all, ", "));
      }
      instances = {instance};
    } else if (producer->foreach.empty()) {
      instances = {stage_name};
    } else if (!consumer.item.empty() && Spec(consumer.stage)->foreach == producer->foreach) {
      instances = {stage_name + "." + consumer.item};
    } else {
      instances = InstancesOf(*producer);
      if (!list) {
        ThrowInputError(where, "'" + raw + "': stage '" + stage_name + "' runs once per item of '" + producer->foreach +
                                   "', so this names several folders",
                        "Name one (${" + stage_name + "." + sets_.at(producer->foreach).front().name +
                            "}), use it in a list, or run this stage for the same set");
      }
    }
    if (instances.size() == 1 && instances[0] == consumer.name) {
      ThrowInputError(where, "'" + raw + "': a stage cannot read its own output");
    }
    std::vector<StageInput> out;
    for (const std::string& instance : instances) {
      out.push_back({name, kRunDirVariable + ("/" + instance) + sub, instance, where, label});
    }
    return out;
  }

  std::vector<std::string> Texts(const YAML::Node& value, const std::string& where, bool* is_list) {
    *is_list = value.IsSequence();
    std::vector<std::string> out;
    if (value.IsScalar()) return {value.Scalar()};
    if (value.IsSequence()) {
      for (const YAML::Node& v : value) {
        if (!v.IsScalar()) ThrowInputError(where, "expected a list of paths or values");
        out.push_back(v.Scalar());
      }
      return out;
    }
    ThrowInputError(where, "expected a path or value, or a list of them");
  }

  void PlanInputs(const StageSpec& spec, const YAML::Node& inputs, PlannedStage* stage) {
    if (!inputs || inputs.IsNull()) return;
    const ToolSchema& schema = *stage->schema;
    std::vector<std::string> positional;
    for (const auto& kv : inputs) {
      const std::string key = kv.first.Scalar();
      const std::string where = Position(*name_, kv.first.Mark()) + " (stages." + spec.name + ".inputs." + key + ")";
      bool list = false;
      const std::vector<std::string> texts = Texts(kv.second, where, &list);
      if (key == "args") {
        if (schema.positionals.empty()) ThrowInputError(where, "legtrack-" + stage->tool->name + " takes no positional arguments");
        for (const std::string& t : texts) {
          for (const StageInput& in : ResolvePath(t, "args", where, *stage, true)) {
            stage->inputs.push_back(in);
            positional.push_back(in.label + in.path);
          }
        }
        continue;
      }
      const std::string flag = CheckFlag(key, schema, *stage, where);
      if (schema.flags.at(flag) == 0) ThrowInputError(where, flag + " is a switch, not a path: put it under `flags`");
      for (const std::string& t : texts) {
        for (const StageInput& in : ResolvePath(t, flag, where, *stage, list || schema.flags.at(flag) < 0)) {
          stage->inputs.push_back(in);
          stage->args.push_back(flag);
          stage->args.push_back(in.label + in.path);
        }
      }
    }
    stage->args.insert(stage->args.end(), positional.begin(), positional.end());
  }

  std::string CheckFlag(const std::string& key, const ToolSchema& schema, const PlannedStage& stage,
                        const std::string& where) {
    const std::string flag = key.rfind("--", 0) == 0 ? key : "--" + key;
    for (const char* reserved : {"--out", "--config", "--version", "--help", "--options-schema", "--overwrite", "--resume"}) {
      if (flag == reserved) ThrowInputError(where, "legtrack-run sets " + flag + " itself", "Remove it");
    }
    if (schema.flags.count(flag) == 0) {
      std::vector<std::string> names;
      for (const auto& [n, v] : schema.flags) {
        if (n.rfind("--", 0) == 0) names.push_back(n.substr(2));
      }
      ThrowInputError(where, "legtrack-" + stage.tool->name + " has no flag " + flag, "Its flags: " + Join(names, ", "));
    }
    return flag;
  }

  void PlanFlags(const YAML::Node& flags, PlannedStage* stage) {
    if (!flags || flags.IsNull()) return;
    for (const auto& kv : flags) {
      const std::string key = kv.first.Scalar();
      const std::string where = Position(*name_, kv.first.Mark()) + " (stages." + stage->stage + ".flags." + key + ")";
      const std::string flag = CheckFlag(key, *stage->schema, *stage, where);
      bool list = false;
      const std::vector<std::string> values = Texts(kv.second, where, &list);
      for (const std::string& v : values) {
        if (v.find("${") != std::string::npos) {
          ThrowInputError(where, "'" + v + "' names a stage's output in `flags`", "Put it under `inputs`, where it is checked and hashed");
        }
      }
      if (stage->schema->flags.at(flag) == 0) {
        bool on = false;
        if (list || !YAML::convert<bool>::decode(kv.second, on)) ThrowInputError(where, flag + " is a switch: give true or false");
        if (on) stage->args.push_back(flag);
        continue;
      }
      for (const std::string& v : values) {
        stage->args.push_back(flag);
        stage->args.push_back(v);
      }
    }
  }

  void PlanOptions(const StageSpec& spec, YAML::Node options, PlannedStage* stage) {
    if (!options || options.IsNull()) return;
    const ToolSchema& schema = *stage->schema;
    const std::string tool = "legtrack-" + stage->tool->name;
    const std::string path = "stages." + spec.name + ".options";
    if (schema.flags.count("--config") == 0) {
      ThrowInputError(spec.where + " (" + path + ")", tool + " reads no options file", "Give its values under `flags`");
    }
    SchemaOptions fields = SchemaOptions::FromSchema(schema.options, tool);
    for (const std::string& dotted : fields.PathKeys()) {
      ResolvePathOption(dotted, path, &options, stage);
    }
    ReadOptionFields(YamlMap(options, name_, path), [&](OptionVisitor& visit) { fields.Visit(visit); });
    YAML::Emitter out;
    out << YAML::BeginMap;
    EmitOptionFields(out, [&](OptionVisitor& visit) { fields.Visit(visit); });
    out << YAML::EndMap;
    stage->options_yaml = std::string(out.c_str()) + "\n";
  }

  // A path field given in `options`: an input (or, for the output fields, refused); its value
  // replaced by the planned path in a rebuilt mapping (the nodes are shared with the file's).
  void ResolvePathOption(const std::string& dotted, const std::string& path, YAML::Node* options, PlannedStage* stage) {
    const std::vector<std::string> keys = SplitTrimmed(dotted, '.');
    // (YAML::Node's operator= writes through to the node it refers to; reset() rebinds.)
    YAML::Node key_node, value;
    YAML::Node parent(*options);
    for (size_t i = 0; i < keys.size(); ++i) {
      bool found = false;
      if (!parent.IsMap()) return;
      for (const auto& kv : parent) {
        if (kv.first.Scalar() == keys[i]) {
          key_node.reset(kv.first);
          value.reset(kv.second);
          found = true;
        }
      }
      if (!found) return;
      parent.reset(value);
    }
    const std::string where = Position(*name_, key_node.Mark()) + " (" + path + "." + dotted + ")";
    if (keys.back() == "out" || keys.back() == "out_dir") ThrowInputError(where, "legtrack-run sets the output itself", "Remove it");
    if (!value.IsScalar() || value.Scalar().empty()) return;  // the reader reports a wrong type
    const std::vector<StageInput> inputs = ResolvePath(value.Scalar(), "options: " + dotted, where, *stage, false);
    stage->inputs.push_back(inputs.front());
    options->reset(ReplaceAt(*options, keys, 0, inputs.front().path));
  }

  static YAML::Node ReplaceAt(const YAML::Node& node, const std::vector<std::string>& keys, size_t at, const std::string& value) {
    YAML::Node out(YAML::NodeType::Map);
    for (const auto& kv : node) {
      if (kv.first.Scalar() != keys[at]) {
        out.force_insert(kv.first, kv.second);
      } else if (at + 1 == keys.size()) {
        out.force_insert(kv.first, YAML::Node(value));
      } else {
        out.force_insert(kv.first, ReplaceAt(kv.second, keys, at + 1, value));
      }
    }
    return out;
  }

  // A topological order (Kahn's, keeping the file's order among ready stages); a cycle is a problem.
  void Order() {
    std::vector<PlannedStage> ordered;
    std::set<std::string> done;
    std::vector<PlannedStage> left = std::move(pipeline_.stages);
    while (!left.empty()) {
      auto ready = std::find_if(left.begin(), left.end(), [&](const PlannedStage& s) {
        return std::all_of(s.waits_for.begin(), s.waits_for.end(), [&](const std::string& w) { return done.count(w) > 0; });
      });
      if (ready == left.end()) {
        std::vector<std::string> names;
        for (const PlannedStage& s : left) names.push_back(s.name + " (" + s.where + ")");
        problems_.Add("these stages wait for each other in a cycle: " + Join(names, ", "));
        return;
      }
      done.insert(ready->name);
      ordered.push_back(std::move(*ready));
      left.erase(ready);
    }
    pipeline_.stages = std::move(ordered);
  }

  fs::path file_;
  fs::path bin_;
  std::shared_ptr<const std::string> name_;
  Pipeline pipeline_;
  Problems problems_;
  std::map<std::string, std::vector<SetItem>> sets_;
  std::vector<StageSpec> specs_;
};

}  // namespace

const PlannedStage* Pipeline::Find(const std::string& instance) const {
  for (const PlannedStage& s : stages) {
    if (s.name == instance) return &s;
  }
  return nullptr;
}

std::vector<std::string> Pipeline::Match(const std::string& name) const {
  std::vector<std::string> out;
  for (const PlannedStage& s : stages) {
    if (s.name == name || s.stage == name) out.push_back(s.name);
  }
  return out;
}

std::vector<std::string> Pipeline::Downstream(const std::string& instance) const {
  std::set<std::string> reached = {instance};
  for (const PlannedStage& s : stages) {  // in order: a stage's producers come before it
    for (const std::string& w : s.waits_for) {
      if (reached.count(w)) {
        reached.insert(s.name);
        break;
      }
    }
  }
  reached.erase(instance);
  std::vector<std::string> out;
  for (const PlannedStage& s : stages) {
    if (reached.count(s.name)) out.push_back(s.name);
  }
  return out;
}

Pipeline LoadPipeline(const fs::path& file, const fs::path& bin) { return PipelineReader(file, bin).Read(); }

}  // namespace legtrack
