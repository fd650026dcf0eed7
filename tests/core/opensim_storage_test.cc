#include "core/opensim_storage.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "core/data_dir.h"
#include "core/error.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string ErrorOf(const fs::path& path) {
  try {
    ReadOpenSimStorage(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(OpenSimStorage, WrittenMotionReadsBackExactly) {
  const fs::path dir = TempDir("roundtrip");
  const std::vector<std::vector<double>> rows = {{0.0, 12.5, -0.1}, {1.0 / 60.0, 1.0 / 3.0, 1e-300}};
  WriteOpenSimMotion(dir / "a.mot", "Coordinates", {"time", "knee_angle_r", "pelvis_tx"}, rows, true);
  const OpenSimStorage s = ReadOpenSimStorage(dir / "a.mot");
  EXPECT_EQ(s.name, "Coordinates");
  EXPECT_TRUE(s.in_degrees);
  EXPECT_EQ(s.HeaderValue("nRows"), "2");
  EXPECT_EQ(s.column_labels, (std::vector<std::string>{"time", "knee_angle_r", "pelvis_tx"}));
  EXPECT_EQ(s.rows, rows);
  EXPECT_EQ(s.ColumnIndex("pelvis_tx"), 2);
}

// The header's free text is kept apart from its key=value lines; a line starting with the marker
// says legtrack wrote the file.
TEST(OpenSimStorage, FreeHeaderTextIsKeptAndTheLegtrackMarkerFound) {
  const fs::path dir = TempDir("header_text");
  WriteOpenSimMotion(dir / "a.mot", "walk", {"time", "knee_angle_r"}, {{0.0, 1.0}}, true,
                     "Units are degrees.\nnot a key = 3\n");
  const OpenSimStorage a = ReadOpenSimStorage(dir / "a.mot");
  EXPECT_EQ(a.header_text, (std::vector<std::string>{"Units are degrees.", "not a key = 3"}));
  EXPECT_EQ(a.HeaderValue("inDegrees"), "yes");
  EXPECT_FALSE(a.WrittenByLegtrack());
  WriteOpenSimMotion(dir / "b.mot", "walk", {"time", "knee_angle_r"}, {{0.0, 1.0}}, true,
                     std::string(kLegtrackMotionMarker) + " Angles in degrees.");
  EXPECT_TRUE(ReadOpenSimStorage(dir / "b.mot").WrittenByLegtrack());
  EXPECT_EQ(ReadOpenSimStorage(dir / "b.mot").header_entries.size(), 4u);  // version, nRows, nColumns, inDegrees
}

TEST(OpenSimStorage, ReadsVersion3LabelsByCoordinateName) {
  const fs::path dir = TempDir("v3");
  WriteBytes(dir / "c.sto",
            "Coordinates\ninDegrees=no\nnColumns=3\nnRows=2\nDataType=double\nversion=3\nendheader\n"
            "time\t/jointset/hip_r/hip_flexion_r/value\t/jointset/hip_r/hip_flexion_r/speed\n"
            "0.45\t0.39\t1.0\n0.451\t0.40\t1.1\n");
  const OpenSimStorage s = ReadOpenSimStorage(dir / "c.sto");
  EXPECT_FALSE(s.in_degrees);
  EXPECT_TRUE(s.has_in_degrees_key);
  EXPECT_EQ(s.ColumnIndex("hip_flexion_r"), 1);
  EXPECT_EQ(OpenSimCoordinateName("/jointset/hip_r/hip_flexion_r/speed"), "");
}

TEST(OpenSimStorage, BadFilesNameTheProblemAndWhere) {
  const fs::path dir = TempDir("bad");
  WriteBytes(dir / "noend.mot", "Coordinates\nnRows=1\ntime\tknee\n0\t1\n");
  EXPECT_THAT(ErrorOf(dir / "noend.mot"), HasSubstr("no 'endheader'"));
  WriteBytes(dir / "deg.mot", "Coordinates\ninDegrees=maybe\nendheader\ntime\tknee\n0\t1\n");
  EXPECT_THAT(ErrorOf(dir / "deg.mot"), HasSubstr("deg.mot:2"));
  WriteBytes(dir / "num.mot", "Coordinates\nendheader\ntime\tknee\n0\t1\n0.1\tx\n");
  EXPECT_THAT(ErrorOf(dir / "num.mot"), HasSubstr("num.mot line 5, column 2 ('knee')"));
  WriteBytes(dir / "rows.mot", "Coordinates\nnRows=3\nendheader\ntime\tknee\n0\t1\n");
  EXPECT_THAT(ErrorOf(dir / "rows.mot"), HasSubstr("nRows=3"));
  WriteBytes(dir / "ragged.mot", "Coordinates\nendheader\ntime\tknee\n0\t1\t2\n");
  EXPECT_THAT(ErrorOf(dir / "ragged.mot"), HasSubstr("line 4"));
}

// Every field of two storages alike (the numbers bit for bit: operator== on doubles, no NaN here).
void ExpectSameStorage(const OpenSimStorage& a, const OpenSimStorage& b) {
  EXPECT_EQ(a.source, b.source);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.header_entries, b.header_entries);
  EXPECT_EQ(a.in_degrees, b.in_degrees);
  EXPECT_EQ(a.has_in_degrees_key, b.has_in_degrees_key);
  EXPECT_EQ(a.column_labels, b.column_labels);
  EXPECT_EQ(a.rows, b.rows);
  EXPECT_EQ(a.line_numbers, b.line_numbers);
}

// ParseOpenSimStorage (the text already read) reads lines as the file reader always did: CRLF line ends,
// blank lines after endheader and between rows, a last row without a newline; its messages name the
// source it is given with the line.
TEST(OpenSimStorage, TextReaderReadsLinesAndNamesTheSource) {
  const std::string text =
      "Coordinates\r\nversion=1\r\nnRows=2\r\ninDegrees=yes\r\nfree text\r\nendheader\r\n\r\n"
      "time\tknee_angle_r\r\n0\t1.5\r\n\r\n0.01\t-2";
  const OpenSimStorage s = ParseOpenSimStorage(text, "lab/a.mot");
  EXPECT_EQ(s.source, fs::path("lab/a.mot"));
  EXPECT_EQ(s.name, "Coordinates");
  EXPECT_EQ(s.header_entries, (std::vector<std::pair<std::string, std::string>>{
                                  {"version", "1"}, {"nRows", "2"}, {"inDegrees", "yes"}}));
  EXPECT_TRUE(s.in_degrees);
  EXPECT_EQ(s.column_labels, (std::vector<std::string>{"time", "knee_angle_r"}));
  EXPECT_EQ(s.rows, (std::vector<std::vector<double>>{{0.0, 1.5}, {0.01, -2.0}}));
  EXPECT_EQ(s.line_numbers, (std::vector<int>{9, 11}));
  const fs::path dir = TempDir("text");
  WriteBytes(dir / "a.mot", text);
  OpenSimStorage from_file = ReadOpenSimStorage(dir / "a.mot");
  EXPECT_EQ(from_file.source, dir / "a.mot");
  from_file.source = s.source;
  ExpectSameStorage(from_file, s);
  const auto error_of_text = [](const std::string& bad) {
    return test::ErrorOf([&] { ParseOpenSimStorage(bad, "lab/b.mot"); });
  };
  EXPECT_THAT(error_of_text("Coordinates\nendheader\ntime\tknee\n0\t1\n0.1\tx\n"),
              HasSubstr("lab/b.mot line 5, column 2 ('knee'): 'x' is not a number"));
  EXPECT_THAT(error_of_text("Coordinates\nendheader\ntime\tknee\n0\t1\t2\n"), HasSubstr("lab/b.mot line 4"));
  EXPECT_THAT(error_of_text("Coordinates\ninDegrees=maybe\nendheader\n"), HasSubstr("lab/b.mot:2"));
  EXPECT_THAT(error_of_text("Coordinates\nendheader\n\n"), HasSubstr("lab/b.mot:3: no column labels"));
  EXPECT_THAT(error_of_text(""), HasSubstr("lab/b.mot: no 'endheader'"));
}

// On the shared reference files the text reader gives what the file reader gives.
TEST(OpenSimStorage, TextReaderGivesWhatTheFileReaderGivesOnSharedFiles) {
  const auto data = SharedDataDir();
  if (!data) GTEST_SKIP() << "shared data not found: " << SharedDataDirSearched();
  for (const char* relative : {"mocap/opensim_subject01_walk/reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot",
                               "mocap/rajagopal_walk_subject11/reference_ik_rra/coordinates.sto"}) {
    SCOPED_TRACE(relative);
    const fs::path path = *data / relative;
    const OpenSimStorage by_path = ReadOpenSimStorage(path);
    EXPECT_GT(by_path.NumRows(), 70u);
    ExpectSameStorage(ParseOpenSimStorage(test::ReadBytes(path), path), by_path);
  }
}

TEST(OpenSimStorage, ReadsTheSharedReferenceFiles) {
  const auto data = SharedDataDir();
  if (!data) GTEST_SKIP() << "shared data not found: " << SharedDataDirSearched();
  const OpenSimStorage gait = ReadOpenSimStorage(
      *data / "mocap/opensim_subject01_walk/reference_ik/gait2354_OutputReference_subject01_walk1_ik.mot");
  EXPECT_TRUE(gait.in_degrees);
  EXPECT_EQ(gait.NumRows(), 73u);
  EXPECT_EQ(gait.column_labels.size(), 24u);
  const OpenSimStorage rra = ReadOpenSimStorage(*data / "mocap/rajagopal_walk_subject11/reference_ik_rra/coordinates.sto");
  EXPECT_FALSE(rra.in_degrees);
  EXPECT_EQ(rra.NumRows(), 1350u);
  EXPECT_GE(rra.ColumnIndex("knee_angle_r"), 0);
}

}  // namespace
}  // namespace legtrack
