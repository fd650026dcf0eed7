#include <filesystem>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/yaml_io.h"
#include "core/yaml_kind.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;
using ::legtrack::test::ErrorOf;

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

TEST(Csv, RoundTripsDoublesExactly) {
  const fs::path dir = TempDir("csv_roundtrip");
  const std::vector<std::vector<double>> rows = {{0.1, -1e-300, 3.141592653589793}, {1.0 / 3.0, 2e17, -0.0}};
  WriteNumericCsv(dir / "a.csv", {"x", "y", "z"}, rows);
  const CsvTable t = ReadNumericCsv(dir / "a.csv");
  ASSERT_EQ(t.header, (std::vector<std::string>{"x", "y", "z"}));
  ASSERT_EQ(t.rows.size(), 2u);
  for (size_t i = 0; i < rows.size(); ++i)
    for (size_t j = 0; j < 3; ++j) EXPECT_EQ(t.rows[i][j], rows[i][j]);
  EXPECT_EQ(t.line_numbers, (std::vector<int>{2, 3}));
}

// Comments written before the header come back in CsvTable::comments; one after the header is
// skipped but not kept, and the line numbers count the comment lines.
TEST(Csv, CommentsBeforeTheHeaderAreKept) {
  const fs::path dir = TempDir("csv_comments");
  WriteNumericCsv(dir / "a.csv", {"x"}, {{1.5}}, {"what this is", "second note"});
  const CsvTable t = ReadNumericCsv(dir / "a.csv");
  EXPECT_EQ(t.comments, (std::vector<std::string>{"what this is", "second note"}));
  EXPECT_EQ(t.header, (std::vector<std::string>{"x"}));
  EXPECT_EQ(t.line_numbers, (std::vector<int>{4}));
  WriteBytes(dir / "b.csv", "  #  spaced\nx\n# after the header\n2\n");
  const CsvTable b = ReadNumericCsv(dir / "b.csv");
  EXPECT_EQ(b.comments, (std::vector<std::string>{"spaced"}));
  EXPECT_EQ(b.rows, (std::vector<std::vector<double>>{{2.0}}));
}

TEST(Csv, NonNumberNamesFileLineAndColumn) {
  const fs::path dir = TempDir("csv_bad");
  WriteBytes(dir / "b.csv", "# comment\nx,knee\n1,2\n3,abc\n");
  const std::string msg = ErrorOf([&] { ReadNumericCsv(dir / "b.csv"); });
  EXPECT_THAT(msg, HasSubstr("b.csv line 4, column 2 ('knee')"));
  EXPECT_THAT(msg, HasSubstr("'abc' is not a number"));
}

TEST(Csv, RaggedRowAndNanAndMissingColumnAreErrors) {
  const fs::path dir = TempDir("csv_ragged");
  WriteBytes(dir / "r.csv", "a,b\n1,2\n3\n");
  EXPECT_THAT(ErrorOf([&] { ReadNumericCsv(dir / "r.csv"); }), HasSubstr("line 3: expected 2 fields"));
  WriteBytes(dir / "n.csv", "a,b\n1,nan\n");
  EXPECT_THAT(ErrorOf([&] { ReadNumericCsv(dir / "n.csv"); }), HasSubstr("'nan' is not a number"));
  CsvReadOptions allow;
  allow.allow_nan = true;
  EXPECT_TRUE(std::isnan(ReadNumericCsv(dir / "n.csv", allow).rows[0][1]));
  WriteBytes(dir / "ok.csv", "a,b\n1,2\n");
  const CsvTable ok = ReadNumericCsv(dir / "ok.csv");
  EXPECT_THAT(ErrorOf([&] { ok.RequireColumn("knee_angle_r"); }),
              HasSubstr("missing column 'knee_angle_r' (columns present: a, b)"));
}

TEST(Yaml, DuplicateKeyIsRejectedWithPosition) {
  const std::string msg = ErrorOf([] { YamlFile::Parse("a: 1\nb:\n  c: 2\n  c: 3\n", "m.yaml"); });
  EXPECT_THAT(msg, HasSubstr("m.yaml:4:3: duplicate key 'c' (first at line 3)"));
}

TEST(Yaml, MissingKeyWrongTypeAndUnknownKeyNamePositions) {
  const YamlFile file = YamlFile::Parse("segments:\n  thigh: {length: abc}\nextra: 1\n", "m.yaml");
  const YamlMap root = file.RootMap();
  const YamlMap thigh = root.Map("segments").Map("thigh");
  EXPECT_THAT(ErrorOf([&] { thigh.Get<double>("length"); }),
              HasSubstr("m.yaml:2:11 (key 'segments.thigh.length'): expected a number, got 'abc'"));
  EXPECT_THAT(ErrorOf([&] { thigh.Get<double>("girth"); }), HasSubstr("missing key 'segments.thigh.girth'"));
  EXPECT_THAT(ErrorOf([&] { root.Finish(); }), HasSubstr("m.yaml:3:1: unknown key 'extra'"));
}

TEST(Yaml, ReadsTypedValuesAndListsAndWritesNumbersExactly) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "x" << YAML::Value << YamlNumber(0.1) << YAML::Key << "v" << YAML::Value;
  EmitNumberList(out, {1.0 / 3.0, -2.5});
  out << YAML::Key << "name" << YAML::Value << "hip" << YAML::EndMap;
  const YamlFile file = YamlFile::Parse(out.c_str(), "w.yaml");
  const YamlMap root = file.RootMap();
  EXPECT_EQ(root.Get<double>("x"), 0.1);
  EXPECT_EQ(root.GetVector("v", 2), (std::vector<double>{1.0 / 3.0, -2.5}));
  EXPECT_EQ(root.Get<std::string>("name"), "hip");
  EXPECT_EQ(root.GetOr<int>("missing", 7), 7);
  EXPECT_THAT(ErrorOf([&] { root.GetVector("v", 3); }), HasSubstr("expected 3 numbers, found 2"));
  root.Finish();
}

// Binary bytes given as YAML (an image, a UTF-16 file): named as not a text file, with the line and
// the byte, before the YAML parser's "unknown escape character".
TEST(Yaml, ABinaryFileIsNamedAsNotText) {
  const fs::path dir = TempDir("yaml_binary");
  WriteBytes(dir / "picture.yaml", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR\"\\\x9c", 20));
  const std::string png = ErrorOf([&] { YamlFile::Load(dir / "picture.yaml"); });
  EXPECT_THAT(png, HasSubstr((dir / "picture.yaml").string() + ":1: this is not a text (YAML) file: byte 0x89 at offset 0"));
  EXPECT_THAT(png, Not(HasSubstr("escape")));
  EXPECT_THAT(ErrorOf([&] { YamlFile::Parse(std::string("a: 1\nb: \0\n", 10), "n.yaml"); }),
              HasSubstr("n.yaml:2: this is not a text (YAML) file: byte 0x00 at offset 8 (a NUL byte)"));
  EXPECT_THAT(ErrorOf([&] { YamlFile::Parse("a: \xff\xfe\n", "latin.yaml"); }),
              HasSubstr("latin.yaml:1: this is not a text (YAML) file: byte 0xFF at offset 3 is not UTF-8 text"));
  // UTF-8 text (a byte-order mark, accents, tabs, CRLF) is text.
  const YamlFile text = YamlFile::Parse("\xef\xbb\xbfname: M\xc3\xbcller\r\nnote:\t\"\xe2\x82\xac\"\r\n", "utf8.yaml");
  EXPECT_EQ(text.RootMap().Get<std::string>("name"), "M\xc3\xbcller");
}

// The wrong kind of legtrack file is named for what it is.
TEST(Yaml, TheKindOfALegtrackFileIsToldByItsKeys) {
  auto kind = [](const std::string& text) { return GuessLegtrackYamlKind(YAML::Load(text)).kind; };
  EXPECT_EQ(kind("family: tag36h11\ntags: []\n"), "a calibration target file");
  EXPECT_EQ(kind("cameras: []\nworld: {}\n"), "a rig file");
  EXPECT_EQ(kind("format: legtrack_leg_model\nversion: 1\n"), "a leg model file");
  EXPECT_EQ(kind("samples: p.samples.csv\njoint_names: [knee_angle_r]\nsigma: 0.1\n"), "a pose prior file");
  EXPECT_EQ(kind("frame_rate: 60\nframe_pattern: x\ncameras: []\n"), "a session file (session.yaml)");
  EXPECT_EQ(kind("preset: small\nframes: 3\n"), "a scenario file");
  EXPECT_EQ(kind("a: 1\n"), "");
  const YamlFile target = YamlFile::Parse("family: tag36h11\ntags: []\n", "cube.yaml");
  EXPECT_EQ(ErrorOf([&] { RejectOtherLegtrackKind(target, "a rig file", "Give the rig"); }),
            "cube.yaml: this is a calibration target file (it has 'family:' and 'tags:'), not a rig file. Give the rig");
  EXPECT_EQ(ErrorOf([&] { RejectOtherLegtrackKind(target, "a calibration target file", ""); }), "(no error)");
}

TEST(AtomicFile, UncommittedWriterLeavesTheOldFileAndNoTemporary) {
  const fs::path dir = TempDir("atomic");
  WriteFileAtomically(dir / "out.txt", "old");
  {
    AtomicFileWriter writer(dir / "out.txt");
    writer.stream() << "half-written";
  }
  EXPECT_EQ(ReadFileToString(dir / "out.txt"), "old");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
  AtomicFileWriter writer(dir / "out.txt");
  writer.stream() << "new";
  writer.Commit();
  EXPECT_EQ(ReadFileToString(dir / "out.txt"), "new");
}

TEST(Hash, Sha256MatchesKnownVector) {
  EXPECT_EQ(Sha256OfBytes("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

}  // namespace
}  // namespace legtrack
