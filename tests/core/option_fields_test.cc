// Declared option fields: one list serves the YAML reader, the YAML writer and the command line.
#include <gmock/gmock.h>
#include <map>
#include <gtest/gtest.h>

#include "core/option_cli.h"
#include "core/option_fields.h"
#include "core/option_schema.h"
#include "core/option_yaml.h"
#include "core/yaml_io.h"
#include "tests/option_flags.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::testing::HasSubstr;

enum class Shape { kRound, kSquare };
constexpr EnumName<Shape> kShapeNames[] = {{Shape::kRound, "round"}, {Shape::kSquare, "square"}};

struct FilterOptions {
  double cutoff_hz = 6.0;
  std::vector<std::string> joints = {"knee"};
};
struct ToyOptions {
  int count = 3;
  double scale = 0.5;
  bool verbose = false;
  bool pictures = true;
  std::string label = "walk";
  std::uint64_t seed = 7;
  Shape shape = Shape::kRound;
  double centre[3] = {0.0, 0.0, 1.0};
  FilterOptions filter;
  int hidden = 1;
  bool snap = true;
};

void VisitFields(FilterOptions& o, OptionVisitor& v) {
  v.Field({"cutoff_hz", "Low-pass cut-off, Hz"}, &o.cutoff_hz);
  v.Field({"joints", "Joints filtered"}, &o.joints);
}
void VisitFields(ToyOptions& o, OptionVisitor& v) {
  v.Field({"count", "How many"}, &o.count);
  v.Field({"scale", "Scale factor", "--factor"}, &o.scale);
  v.Field({"verbose", "Talk more"}, &o.verbose);
  v.Field({"pictures", "Write pictures", "!--no-pictures"}, &o.pictures);
  v.Field({"label", "A name"}, &o.label);
  v.Field({"seed", "Random seed"}, &o.seed);
  VisitChoice(v, {"shape", "The shape"}, &o.shape, kShapeNames, "shape");
  v.Field({"centre", "Centre, m"}, o.centre, 3);
  v.Section({"filter", "The filter"}, [&] { VisitFields(o.filter, v); });
  v.Field({"hidden", "Only in YAML", kNoFlag}, &o.hidden);
  v.Field({"snap", "On by default, so its flag takes a value"}, &o.snap);
}

std::string ToYaml(const ToyOptions& o) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  EmitOptions(out, o);
  out << YAML::EndMap;
  return out.c_str();
}

ToyOptions FromYaml(const std::string& text, ToyOptions o = {}) {
  const YamlFile file = YamlFile::Parse(text, "toy.yaml");
  ReadOptions(file.RootMap(), &o);
  return o;
}

// Parses a command line over `base` the way a tool's main does.
ToyOptions FromArgs(std::vector<std::string> args, ToyOptions base = {}) {
  return test::ParseOptionFlags(std::move(args), base);
}

TEST(OptionFields, YamlRoundTripGivesTheSameOptions) {
  ToyOptions o;
  o.count = 11;
  o.scale = 0.1;
  o.verbose = true;
  o.pictures = false;
  o.label = "run: 2";
  o.seed = 123456789012345;
  o.shape = Shape::kSquare;
  o.centre[1] = -2.5;
  o.filter.cutoff_hz = 1.0 / 3.0;
  o.filter.joints = {"hip", "ankle"};
  o.hidden = 9;
  const std::string text = ToYaml(o);
  const ToyOptions back = FromYaml(text);
  EXPECT_EQ(ToYaml(back), text);
  EXPECT_EQ(back.filter.cutoff_hz, 1.0 / 3.0);
  EXPECT_EQ(back.seed, 123456789012345u);
  EXPECT_EQ(back.shape, Shape::kSquare);
  EXPECT_THAT(text, HasSubstr("shape: square"));
  EXPECT_THAT(text, HasSubstr("filter:\n  cutoff_hz:"));
}

TEST(OptionFields, AbsentKeysKeepTheirValues) {
  const ToyOptions o = FromYaml("count: 4\nfilter:\n  joints: [hip]\n");
  EXPECT_EQ(o.count, 4);
  EXPECT_EQ(o.scale, 0.5);
  EXPECT_EQ(o.filter.cutoff_hz, 6.0);
  EXPECT_EQ(o.filter.joints, std::vector<std::string>{"hip"});
}

TEST(OptionFields, YamlErrorsNameTheFilePositionAndKey) {
  const std::string unknown = ErrorOf([] { FromYaml("count: 4\nfilter:\n  cutof_hz: 3\n"); });
  EXPECT_THAT(unknown, HasSubstr("toy.yaml:3:3"));
  EXPECT_THAT(unknown, HasSubstr("filter.cutof_hz"));
  EXPECT_THAT(unknown, HasSubstr("cutoff_hz"));  // the known keys are listed
  const std::string type = ErrorOf([] { FromYaml("count: many\n"); });
  EXPECT_THAT(type, HasSubstr("toy.yaml:1:1"));
  EXPECT_THAT(type, HasSubstr("'count'"));
  const std::string choice = ErrorOf([] { FromYaml("shape: oval\n"); });
  EXPECT_THAT(choice, HasSubstr("unknown shape 'oval'"));
  EXPECT_THAT(choice, HasSubstr("round, square"));
  const std::string size = ErrorOf([] { FromYaml("centre: [1, 2]\n"); });
  EXPECT_THAT(size, HasSubstr("expected 3 numbers"));
  const std::string seed = ErrorOf([] { FromYaml("seed: -1\n"); });
  EXPECT_THAT(seed, HasSubstr("whole number"));
}

TEST(OptionFields, FlagsAreNamedFromTheKeysAndApplyOverTheBase) {
  ToyOptions base = FromYaml("count: 4\nlabel: from_yaml\n");
  const ToyOptions o = FromArgs({"--count", "12", "--factor", "2.5", "--verbose", "--no-pictures", "--shape",
                                 "square", "--centre", "1,2,3", "--filter-cutoff-hz", "8", "--filter-joints",
                                 "hip,knee", "--filter-joints", "ankle", "--seed", "42"},
                                base);
  EXPECT_EQ(o.count, 12);
  EXPECT_EQ(o.scale, 2.5);
  EXPECT_TRUE(o.verbose);
  EXPECT_FALSE(o.pictures);
  EXPECT_EQ(o.label, "from_yaml");  // not given: the YAML's value stays
  EXPECT_EQ(o.shape, Shape::kSquare);
  EXPECT_EQ(o.centre[2], 3.0);
  EXPECT_EQ(o.filter.cutoff_hz, 8.0);
  EXPECT_EQ(o.filter.joints, (std::vector<std::string>{"hip", "knee", "ankle"}));
  EXPECT_EQ(o.seed, 42u);
  EXPECT_EQ(o.hidden, 1);
  EXPECT_FALSE(FromArgs({"--snap", "false"}).snap);
  EXPECT_TRUE(FromArgs({"--snap", "true"}).snap);
  EXPECT_THAT(ErrorOf([] { FromArgs({"--snap", "maybe"}); }), HasSubstr("--snap"));
}

TEST(OptionFields, AFlagValueIsCheckedAsTheYamlKeyIsAndTheErrorNamesTheFlag) {
  const std::string type = ErrorOf([] { FromArgs({"--count", "many"}); });
  EXPECT_THAT(type, HasSubstr("--count"));
  EXPECT_THAT(type, HasSubstr("expected an integer"));
  const std::string nested = ErrorOf([] { FromArgs({"--filter-cutoff-hz", "fast"}); });
  EXPECT_THAT(nested, HasSubstr("--filter-cutoff-hz"));
  EXPECT_THAT(nested, HasSubstr("filter.cutoff_hz"));
  const std::string choice = ErrorOf([] { FromArgs({"--shape", "oval"}); });
  EXPECT_THAT(choice, HasSubstr("--shape"));
  EXPECT_THAT(choice, HasSubstr("round, square"));
  EXPECT_THROW(FromArgs({"--hidden", "3"}), CLI::ParseError);  // a YAML-only field has no flag
}

TEST(OptionFields, HelpShowsEveryFlagWithItsHelpAndDefault) {
  ToyOptions base;
  CLI::App app{"toy"};
  OptionFlags flags(&app, base);
  const std::string help = app.help();
  for (const char* flag : {"--count", "--factor", "--verbose", "--no-pictures", "--label", "--seed", "--shape",
                           "--centre", "--filter-cutoff-hz", "--filter-joints"}) {
    EXPECT_THAT(help, HasSubstr(flag));
  }
  EXPECT_THAT(help, HasSubstr("Low-pass cut-off, Hz"));
  EXPECT_THAT(help, HasSubstr("{round,square}"));
  EXPECT_THAT(help, HasSubstr("0.5"));  // the default of --factor
  EXPECT_THAT(help, ::testing::Not(HasSubstr("--hidden")));
}

TEST(OptionFields, AConfigFileIsReadBeforeTheFlagsAndItsErrorsNameIt) {
  const std::filesystem::path dir = test::TempDir("option_fields_config");
  test::WriteBytes(dir / "toy.yaml", "count: 4\nlabel: from_file\nfilter:\n  cutoff_hz: 2\n");
  const ToyOptions o = FromArgs({"--config", (dir / "toy.yaml").string(), "--count", "5"});
  EXPECT_EQ(o.count, 5);  // the flag wins
  EXPECT_EQ(o.label, "from_file");
  EXPECT_EQ(o.filter.cutoff_hz, 2.0);
  test::WriteBytes(dir / "bad.yaml", "count: 4\nlabl: x\n");
  const std::string error = ErrorOf([&] { FromArgs({"--config", (dir / "bad.yaml").string()}); });
  EXPECT_THAT(error, HasSubstr("bad.yaml:2:1"));
  EXPECT_THAT(error, HasSubstr("unknown key 'labl'"));
}

TEST(OptionFields, WasGivenTellsWhichFlagsTheCommandLineHeld) {
  ToyOptions base;
  CLI::App app{"toy"};
  OptionFlags flags(&app, base);
  std::vector<std::string> args = {"2", "--count"};  // CLI11 takes them last first
  app.parse(args);
  EXPECT_TRUE(flags.WasGiven("--count"));
  EXPECT_FALSE(flags.WasGiven("--factor"));
}

// The schema a tool prints with --options-schema stands in for its options struct: read through the
// same reader, a document gives the same values (written back the same) and the same errors.
SchemaOptions ToySchema() {
  ToyOptions defaults;
  YAML::Emitter out;
  EmitOptionSchema(out, [&](OptionVisitor& visit) { VisitFields(defaults, visit); });
  return SchemaOptions::FromSchema(YAML::Load(out.c_str()), "toy --options-schema");
}

std::string SchemaToYaml(SchemaOptions& schema) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  EmitOptionFields(out, [&](OptionVisitor& visit) { schema.Visit(visit); });
  out << YAML::EndMap;
  return out.c_str();
}

std::string SchemaErrorOf(const std::string& text) {
  SchemaOptions schema = ToySchema();
  return ErrorOf([&] {
    ReadOptionFields(YamlFile::Parse(text, "toy.yaml").RootMap(), [&](OptionVisitor& visit) { schema.Visit(visit); });
  });
}

TEST(OptionSchema, StandsInForTheOptionsStructInReadingAndWriting) {
  SchemaOptions defaults = ToySchema();
  EXPECT_EQ(SchemaToYaml(defaults), ToYaml(ToyOptions{}));
  const std::string text =
      "count: 11\nscale: 0.1\nverbose: true\nlabel: \"run: 2\"\nseed: 123456789012345\nshape: square\n"
      "centre: [0, -2.5, 1]\nfilter:\n  joints: [hip, ankle]\nhidden: 9\n";
  SchemaOptions schema = ToySchema();
  ReadOptionFields(YamlFile::Parse(text, "toy.yaml").RootMap(), [&](OptionVisitor& visit) { schema.Visit(visit); });
  EXPECT_EQ(SchemaToYaml(schema), ToYaml(FromYaml(text)));
  EXPECT_EQ(ToySchema().PathKeys(), std::vector<std::string>{});
}

TEST(OptionSchema, GivesTheStructsErrorsAtTheSamePlaces) {
  for (const std::string text : {"count: 4\nfilter:\n  cutof_hz: 3\n", "count: many\n", "centre: [1, 2]\n",
                                 "seed: -1\n", "verbose: perhaps\n"}) {
    EXPECT_EQ(SchemaErrorOf(text), ErrorOf([&] { FromYaml(text); })) << text;
  }
  const std::string choice = SchemaErrorOf("count: 2\nshape: oval\n");
  EXPECT_EQ(choice, ErrorOf([] { FromYaml("count: 2\nshape: oval\n"); }));
  EXPECT_THAT(choice, HasSubstr("toy.yaml:2:1 (key 'shape')"));
  EXPECT_THAT(choice, HasSubstr("unknown shape 'oval'"));
  EXPECT_THAT(choice, HasSubstr("round, square"));
}

TEST(OptionSchema, TheFlagPrintsTheFieldsAndEveryCommandLineOption) {
  ToyOptions base;
  CLI::App app{"toy"};
  std::vector<std::string> inputs;
  app.add_option("inputs", inputs, "Input files");
  app.add_option("--session", inputs, "A folder");
  OptionFlags flags(&app, base);
  testing::internal::CaptureStdout();
  const std::vector<std::string> args = {"--options-schema"};
  try {
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    app.parse(reversed);
    ADD_FAILURE() << "--options-schema did not end the parse";
  } catch (const CLI::Success&) {
  }
  const YAML::Node doc = YAML::Load(testing::internal::GetCapturedStdout());
  EXPECT_EQ(doc["legtrack_options_schema"].as<int>(), 1);
  SchemaOptions schema = SchemaOptions::FromSchema(doc["options"], "toy");
  EXPECT_EQ(SchemaToYaml(schema), ToYaml(base));
  std::map<std::string, int> values;
  for (const YAML::Node& f : doc["flags"]) values[f["name"].as<std::string>()] = f["values"].as<int>();
  EXPECT_EQ(values.at("inputs"), -1);
  EXPECT_EQ(values.at("--session"), -1);
  EXPECT_EQ(values.at("--count"), 1);
  EXPECT_EQ(values.at("--verbose"), 0);
  EXPECT_EQ(values.at("--config"), 1);
  EXPECT_EQ(values.count("--options-schema"), 0u);
}

}  // namespace
}  // namespace legtrack
