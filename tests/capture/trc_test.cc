#include "capture/trc.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "capture/recording_io.h"
#include "core/hash.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::FileOpenCounter;
using ::legtrack::test::ReadBytes;
using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;
using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// What SOURCES.md states for every TRC in the shared folder (gap counts are exact counts of the
// missing samples in the files, which SOURCES.md describes as "r_thigh5 in ~90% of frames" etc.).
struct TrcFact {
  const char* path;
  int frames;
  double rate;
  int markers;
  LengthUnit units;
  double first_time;
  double last_time;
  int missing_samples;
  std::map<std::string, int> missing_by_marker;
};

const std::vector<TrcFact>& TrcFacts() {
  static const std::vector<TrcFact> facts = {
      {"opensim_subject01_walk/subject01_walk1.trc", 151, 60, 41, LengthUnit::kMillimetre, 0.0, 2.5, 0, {}},
      {"opensim_subject01_walk/subject01_static.trc", 300, 60, 49, LengthUnit::kMillimetre, 0.0, 4.983, 0, {}},
      {"rajagopal_walk_subject11/motion_capture_walk.trc", 238, 100, 41, LengthUnit::kMillimetre, 0.0, 2.37, 0, {}},
      {"rajagopal_walk_subject11/static_walk_1.trc", 287, 100, 64, LengthUnit::kMillimetre, 0.0, 2.86, 0, {}},
      {"rajagopal_walk_subject11/static_walk_2.trc", 153, 100, 41, LengthUnit::kMillimetre, 0.0, 1.52, 0, {}},
      {"rajagopal_run_subject/motion_capture_run.trc", 510, 100, 42, LengthUnit::kMillimetre, 0.23, 5.32, 0, {}},
      {"rajagopal_run_subject/static_run.trc", 397, 100, 64, LengthUnit::kMillimetre, 0.0, 3.96, 0, {}},
      {"opensim_core_c3d_walking2/std_walking2_markers.trc", 126, 250, 44, LengthUnit::kMillimetre, 0.0, 4.992, 2809,
       {{"RASI", 62}, {"LASI", 72}, {"RLFC", 85}, {"RKJC", 85}}},
      {"addbio_opencap_subject4/MarkerData/walking1.trc", 131, 100, 51, LengthUnit::kMetre, 0.0, 1.30, 125,
       {{"r_thigh5", 121}, {"r_thigh3", 3}, {"L_HJC", 1}}},
      {"addbio_opencap_subject4/MarkerData/walking2.trc", 132, 100, 51, LengthUnit::kMetre, 0.0, 1.31, 127,
       {{"r_thigh5", 123}, {"r_thigh3", 3}, {"L_HJC", 1}}},
      {"addbio_opencap_subject4/MarkerData/walking4.trc", 139, 100, 51, LengthUnit::kMetre, 0.0, 1.38, 130,
       {{"r_thigh5", 127}, {"r_thigh3", 3}}},
      {"addbio_opencap_subject4/MarkerData/walkingTS1.trc", 143, 100, 51, LengthUnit::kMetre, 0.0, 1.42, 135,
       {{"r_thigh5", 131}, {"r_thigh3", 3}, {"L_HJC", 1}}},
      {"addbio_opencap_subject4/MarkerData/walkingTI1.trc", 137, 100, 51, LengthUnit::kMetre, 0.0, 1.36, 134,
       {{"r_thigh5", 127}, {"r_thigh3", 6}, {"L_HJC", 1}}},
      {"addbio_opencap_subject4/MarkerData/walkingTO1.trc", 139, 100, 51, LengthUnit::kMetre, 0.0, 1.38, 144,
       {{"r_thigh5", 128}, {"r_thigh3", 6}, {"L_thigh2", 4}, {"L_thigh4", 6}}},
      {"addbio_opencap_subject4/MarkerData/DJ1.trc", 269, 100, 51, LengthUnit::kMetre, 0.0, 2.68, 4,
       {{"r_5meta", 3}, {"r_toe", 1}}},
      {"addbio_opencap_subject4/MarkerData/DJ2.trc", 271, 100, 51, LengthUnit::kMetre, 0.0, 2.70, 0, {}},
      {"addbio_opencap_subject4/MarkerData/DJ3.trc", 256, 100, 51, LengthUnit::kMetre, 0.0, 2.55, 0, {}},
      {"addbio_opencap_subject4/MarkerData/DJAsym1.trc", 250, 100, 51, LengthUnit::kMetre, 0.0, 2.49, 0, {}},
      {"addbio_opencap_subject4/MarkerData/static1.trc", 517, 100, 55, LengthUnit::kMetre, 0.0, 5.16, 0, {}},
  };
  return facts;
}

TEST(Trc, EveryFileInTheSharedFolderReadsAsSourcesStates) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  int files_on_disk = 0;
  for (const auto& entry : fs::recursive_directory_iterator(mocap)) {
    files_on_disk += entry.path().extension() == ".trc" ? 1 : 0;
  }
  EXPECT_EQ(files_on_disk, static_cast<int>(TrcFacts().size())) << "a TRC in the shared folder has no entry here";
  for (const auto& fact : TrcFacts()) {
    SCOPED_TRACE(fact.path);
    const MarkerRecording r = ReadTrc(mocap / fact.path);
    EXPECT_EQ(r.NumFrames(), fact.frames);
    EXPECT_EQ(r.frame_rate(), fact.rate);
    EXPECT_EQ(r.NumMarkers(), fact.markers);
    EXPECT_EQ(r.source_units(), fact.units);
    EXPECT_EQ(r.source_format(), RecordingFormat::kTrc);
    EXPECT_EQ(r.source_up_axis(), UpAxis::kY);
    EXPECT_NEAR(r.times().front(), fact.first_time, 1e-9);
    EXPECT_NEAR(r.times().back(), fact.last_time, 1e-9);
    EXPECT_EQ(r.NumMissingSamples(), fact.missing_samples);
    for (const auto& [name, missing] : fact.missing_by_marker) {
      EXPECT_EQ(r.NumFrames() - r.NumValidFrames(r.RequireMarker(name)), missing) << name;
    }
    // Physically plausible in metres: every valid marker within a 10 m box.
    for (int f = 0; f < r.NumFrames(); ++f) {
      for (int m = 0; m < r.NumMarkers(); ++m) {
        if (r.IsValid(f, m)) {
          ASSERT_LT(r.Position(f, m).norm(), 10.0) << r.marker_names()[m];
        }
      }
    }
  }
}

TEST(Trc, YUpFilesBecomeZUpWithFeetNearTheFloor) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  // OpenSim's Y-up ground: heel markers at file y ~ 0.04-0.1 m, pelvis ~ 1 m. In our world z is up.
  const MarkerRecording walk = ReadTrc(mocap / "opensim_subject01_walk/subject01_walk1.trc");
  const int asis = walk.RequireMarker("R.ASIS");
  const int heel = walk.RequireMarker("R.Heel");
  EXPECT_NEAR(walk.Position(0, asis).z(), 1.05527502, 1e-9);  // file y 1055.27502 mm
  EXPECT_NEAR(walk.Position(0, asis).x(), 0.61724762, 1e-9);  // file x
  EXPECT_NEAR(walk.Position(0, asis).y(), -0.17078198, 1e-9);  // minus file z
  for (int f = 0; f < walk.NumFrames(); ++f) {
    EXPECT_GT(walk.Position(f, heel).z(), 0.0);
    EXPECT_LT(walk.Position(f, heel).z(), 0.4);  // the heel rises ~0.32 m in swing
    EXPECT_GT(walk.Position(f, asis).z(), 0.9);
  }
  // The right ASIS lies to the right of the left one: world y (left) is smaller.
  EXPECT_LT(walk.Position(0, asis).y(), walk.Position(0, walk.RequireMarker("L.ASIS")).y());

  // The same in a metre file (addbio): units are read, not assumed.
  const MarkerRecording addbio = ReadTrc(mocap / "addbio_opencap_subject4/MarkerData/walking1.trc");
  EXPECT_NEAR(addbio.Position(0, addbio.RequireMarker("C7")).z(), 1.41067, 1e-12);
  EXPECT_NEAR(addbio.Position(0, addbio.RequireMarker("L_5meta")).z(), 0.039537, 1e-12);

  // up_axis z keeps the file's axes.
  TrcReadOptions z_up;
  z_up.up_axis = UpAxis::kZ;
  const MarkerRecording raw = ReadTrc(mocap / "opensim_subject01_walk/subject01_walk1.trc", z_up);
  EXPECT_NEAR(raw.Position(0, asis).y(), 1.05527502, 1e-9);
  EXPECT_EQ(raw.source_up_axis(), UpAxis::kZ);
}

TEST(Trc, HeaderVariantsAreRead) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  // Double tabs between header values and space-padded numbers (Rajagopal walk).
  const MarkerRecording walk = ReadTrc(mocap / "rajagopal_walk_subject11/motion_capture_walk.trc");
  EXPECT_EQ(walk.marker_names().front(), "R.Shoulder");
  EXPECT_EQ(walk.marker_names().back(), "L.Toe");
  // Frame numbers from the Frame# column, starting at 23 (Rajagopal run).
  const MarkerRecording run = ReadTrc(mocap / "rajagopal_run_subject/motion_capture_run.trc");
  EXPECT_EQ(run.frame_numbers().front(), 23);
  EXPECT_EQ(run.frame_numbers().back(), 532);
  EXPECT_EQ(run.metadata().at("trc.OrigDataStartFrame"), "23");
  // Trailing tabs on every header line, a tab-only line 6, "     mm" (static_run).
  const MarkerRecording static_run = ReadTrc(mocap / "rajagopal_run_subject/static_run.trc");
  EXPECT_EQ(static_run.marker_names().front(), "LASI");
  EXPECT_TRUE(static_run.HasMarker("RKJC"));
  // Names preceded by empty cells and "NaN" gaps (OpenSim's own writer, std_walking2_markers.trc).
  const MarkerRecording std_walk = ReadTrc(mocap / "opensim_core_c3d_walking2/std_walking2_markers.trc");
  EXPECT_EQ(std_walk.marker_names().front(), "RTH1");
  EXPECT_EQ(std_walk.marker_names().back(), "RKJC");
  EXPECT_FALSE(std_walk.IsValid(0, 0));
}

MarkerRecording SmallRecording() {
  MarkerRecording r({"A", "B.knee", "c_3"}, 120.0, 4);
  for (int f = 0; f < 4; ++f) {
    r.SetTime(f, 0.5 + f / 120.0);
    r.SetFrameNumber(f, 60 + f);
    for (int m = 0; m < 3; ++m) r.SetPosition(f, m, Eigen::Vector3d(0.1 * f + m, -1.0 / 3.0 * m, 1e-7 + f * 0.123456789));
  }
  r.SetMissing(1, 1);
  r.SetPosition(2, 0, Eigen::Vector3d(1.0, kNaN, 2.0));  // partly missing -> missing
  return r;
}

void ExpectEqualRecordings(const MarkerRecording& a, const MarkerRecording& b, double tolerance) {
  ASSERT_EQ(a.marker_names(), b.marker_names());
  ASSERT_EQ(a.NumFrames(), b.NumFrames());
  EXPECT_EQ(a.frame_rate(), b.frame_rate());
  for (int f = 0; f < a.NumFrames(); ++f) {
    if (tolerance == 0) {
      ASSERT_EQ(a.Time(f), b.Time(f)) << "frame " << f;
    } else {
      ASSERT_NEAR(a.Time(f), b.Time(f), tolerance * std::max(1.0, std::fabs(a.Time(f))));
    }
  }
  EXPECT_EQ(a.frame_numbers(), b.frame_numbers());
  for (int f = 0; f < a.NumFrames(); ++f) {
    for (int m = 0; m < a.NumMarkers(); ++m) {
      ASSERT_EQ(a.IsValid(f, m), b.IsValid(f, m)) << "frame " << f << " marker " << a.marker_names()[m];
      if (!a.IsValid(f, m)) continue;
      for (int k = 0; k < 3; ++k) {
        if (tolerance == 0) {
          ASSERT_EQ(a.Position(f, m)[k], b.Position(f, m)[k]) << "frame " << f << " marker " << m << " axis " << k;
        } else {
          ASSERT_NEAR(a.Position(f, m)[k], b.Position(f, m)[k], tolerance * std::max(1.0, std::fabs(a.Position(f, m)[k])));
        }
      }
    }
  }
}

TEST(Trc, WriteThenReadIsExactInMetres) {
  const fs::path dir = TempDir("roundtrip");
  const MarkerRecording original = SmallRecording();
  EXPECT_FALSE(original.IsValid(2, 0));
  EXPECT_EQ(original.NumMissingSamples(), 2);
  WriteTrc(dir / "small.trc", original);
  const MarkerRecording back = ReadTrc(dir / "small.trc");
  ExpectEqualRecordings(original, back, 0.0);
  EXPECT_EQ(back.source_units(), LengthUnit::kMetre);

  // The header is OpenSim's 5-line layout, tab-separated.
  const std::string text = ReadBytes(dir / "small.trc");
  EXPECT_THAT(text, HasSubstr("PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"));
  EXPECT_THAT(text, HasSubstr("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
                              "OrigDataStartFrame\tOrigNumFrames\n120\t120\t4\t3\tm\t120\t60\t4\n"));
  EXPECT_THAT(text, HasSubstr("Frame#\tTime\tA\t\t\tB.knee\t\t\tc_3\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3\n\n"));
}

TEST(Trc, RealFilesRoundTripExactlyAndInMillimetresToAFewUlp) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const fs::path dir = TempDir("roundtrip_real");
  for (const char* name : {"addbio_opencap_subject4/MarkerData/walkingTO1.trc", "rajagopal_run_subject/motion_capture_run.trc"}) {
    SCOPED_TRACE(name);
    const MarkerRecording original = ReadTrc(mocap / name);
    WriteTrc(dir / "m.trc", original);
    ExpectEqualRecordings(original, ReadTrc(dir / "m.trc"), 0.0);
    TrcWriteOptions mm;
    mm.units = LengthUnit::kMillimetre;
    WriteTrc(dir / "mm.trc", original, mm);
    ExpectEqualRecordings(original, ReadTrc(dir / "mm.trc"), 4e-16);
  }
}

TEST(Trc, ZUpWriteKeepsWorldAxes) {
  const fs::path dir = TempDir("zup");
  TrcWriteOptions options;
  options.up_axis = UpAxis::kZ;
  options.decimals = 6;
  WriteTrc(dir / "z.trc", SmallRecording(), options);
  TrcReadOptions read;
  read.up_axis = UpAxis::kZ;
  ExpectEqualRecordings(SmallRecording(), ReadTrc(dir / "z.trc", read), 1e-6);
  // Read with the default (Y up) the same numbers are rotated: world z = file y.
  const MarkerRecording rotated = ReadTrc(dir / "z.trc");
  EXPECT_NEAR(rotated.Position(0, 2).z(), SmallRecording().Position(0, 2).y(), 1e-6);
}

TEST(Trc, ReadMarkerRecordingChoosesTheReaderByExtension) {
  const fs::path dir = TempDir("by_extension");
  WriteTrc(dir / "a.TRC", SmallRecording());
  EXPECT_EQ(ReadMarkerRecording(dir / "a.TRC").NumFrames(), 4);
  WriteBytes(dir / "a.csv", "x\n");
  EXPECT_THAT(ErrorOf([&] { ReadMarkerRecording(dir / "a.csv"); }), HasSubstr("unknown marker file extension '.csv'"));
}

// The files a gait lab's folder holds besides the recordings: each mistaken for a trial is named with
// where it belongs instead.
TEST(Trc, ReadMarkerRecordingSaysWhereOtherLabFilesGo) {
  const fs::path dir = TempDir("other_files");
  const std::string folder = ErrorOf([&] { ReadMarkerRecording(dir); });
  EXPECT_THAT(folder, HasSubstr(dir.string() + ": is a folder, not a marker recording"));
  EXPECT_THAT(folder, HasSubstr((dir / "*.trc").string()));
  for (const char* name : {"walk_ik.mot", "walk_ik.sto"}) {
    WriteBytes(dir / name, "x\n");
    const std::string error = ErrorOf([&] { ReadMarkerRecording(dir / name); });
    EXPECT_THAT(error, HasSubstr((dir / name).string() + ": unknown marker file extension")) << name;
    EXPECT_THAT(error, HasSubstr("OpenSim motion (joint angles), not markers")) << name;
    EXPECT_THAT(error, HasSubstr("--reference")) << name;
  }
  for (const char* name : {"subject.osim", "subject.yaml"}) {
    WriteBytes(dir / name, "x\n");
    EXPECT_THAT(ErrorOf([&] { ReadMarkerRecording(dir / name); }), HasSubstr("give it to legtrack-convert with --model"))
        << name;
  }
  WriteBytes(dir / "setup.xml", "x\n");
  EXPECT_THAT(ErrorOf([&] { ReadMarkerRecording(dir / "setup.xml"); }), HasSubstr("--ik-setup"));
}

std::string SmallTrcText() {
  return "PathFileType\t4\t(X/Y/Z)\tbad.trc\n"
         "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n"
         "100\t100\t3\t2\tmm\t100\t1\t3\n"
         "Frame#\tTime\tA\t\t\tB\t\t\n"
         "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
         "\n"
         "1\t0.00\t1\t2\t3\t4\t5\t6\n"
         "2\t0.01\t1\t2\t3\t4\t5\t6\n"
         "3\t0.02\t1\t2\t3\t4\t5\t6\n";
}

// Replaces the first occurrence of `from` (which must be present).
void Replace(std::string* text, const std::string& from, const std::string& to) {
  const size_t at = text->find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text->replace(at, from.size(), to);
}

TEST(Trc, SpacesGapsAndShortRowsAreRead) {
  const fs::path dir = TempDir("variants");
  std::string text = SmallTrcText();
  // Space-separated row, an empty cell, a row that leaves out the last marker.
  Replace(&text, "1\t0.00\t1\t2\t3\t4\t5\t6", "1  0.00 1 2 3   4 5 6");
  Replace(&text, "2\t0.01\t1\t2\t3", "2\t0.01\t1\t\t3");
  Replace(&text, "3\t0.02\t1\t2\t3\t4\t5\t6", "3\t0.02\t1\t2\t3");
  WriteBytes(dir / "v.trc", text);
  const MarkerRecording r = ReadTrc(dir / "v.trc");
  ASSERT_EQ(r.NumFrames(), 3);
  EXPECT_TRUE(r.IsValid(0, 0));
  EXPECT_TRUE(r.IsValid(0, 1));
  EXPECT_NEAR(r.Position(0, 1).z(), 0.005, 1e-15);  // file y 5 mm -> world z
  EXPECT_FALSE(r.IsValid(1, 0));
  EXPECT_TRUE(r.IsValid(1, 1));
  EXPECT_TRUE(r.IsValid(2, 0));
  EXPECT_FALSE(r.IsValid(2, 1));
  TrcReadOptions strict;
  strict.allow_short_rows = false;
  EXPECT_THAT(ErrorOf([&] { ReadTrc(dir / "v.trc", strict); }), HasSubstr("v.trc line 9: ragged row: 5 cells"));
}

TEST(Trc, RaggedRowNamesFileAndLine) {
  const fs::path dir = TempDir("ragged");
  std::string text = SmallTrcText();
  Replace(&text, "2\t0.01\t1\t2\t3\t4\t5\t6", "2\t0.01\t1\t2\t3\t4\t5");
  WriteBytes(dir / "ragged.trc", text);
  const std::string error = ErrorOf([&] { ReadTrc(dir / "ragged.trc"); });
  EXPECT_THAT(error, HasSubstr((dir / "ragged.trc").string() + " line 8: ragged row: 7 cells, expected 8"));
  // Too many cells is ragged too.
  text = SmallTrcText();
  Replace(&text, "3\t0.02\t1\t2\t3\t4\t5\t6", "3\t0.02\t1\t2\t3\t4\t5\t6\t7");
  WriteBytes(dir / "long.trc", text);
  EXPECT_THAT(ErrorOf([&] { ReadTrc(dir / "long.trc"); }), HasSubstr("long.trc line 9: ragged row: 9 cells"));
}

TEST(Trc, UnknownUnitsNameFileAndLine) {
  const fs::path dir = TempDir("units");
  std::string text = SmallTrcText();
  Replace(&text, "\tmm\t", "\tinch\t");
  WriteBytes(dir / "inch.trc", text);
  EXPECT_THAT(ErrorOf([&] { ReadTrc(dir / "inch.trc"); }),
              HasSubstr((dir / "inch.trc").string() +
                        " line 3 (Units): unknown units 'inch'. Use one of: mm (millimetres), cm (centimetres), m (metres)"));
  // Other units are converted.
  text = SmallTrcText();
  Replace(&text, "\tmm\t", "\tcm\t");
  WriteBytes(dir / "cm.trc", text);
  EXPECT_NEAR(ReadTrc(dir / "cm.trc").Position(0, 0).z(), 0.02, 1e-15);
}

TEST(Trc, OtherBadInputIsAClearError) {
  const fs::path dir = TempDir("bad");
  auto error_for = [&](const std::string& from, const std::string& to) {
    std::string text = SmallTrcText();
    Replace(&text, from, to);
    WriteBytes(dir / "b.trc", text);
    return ErrorOf([&] { ReadTrc(dir / "b.trc"); });
  };
  EXPECT_THAT(error_for("PathFileType", "Path"), HasSubstr("b.trc line 1: not a TRC file"));
  EXPECT_THAT(error_for("\t2\tmm", "\t3\tmm"), HasSubstr("b.trc line 4: line 4 names 2 markers but NumMarkers"));
  EXPECT_THAT(error_for("\tB\t", "\tA\t"), HasSubstr("marker name 'A' appears twice"));
  EXPECT_THAT(error_for("\t5\t6\n3", "\tfive\t6\n3"), HasSubstr("b.trc line 8, column 7 (B Y): 'five' is not a number"));
  EXPECT_THAT(error_for("100\t100\t3", "100\t100\t4"), HasSubstr("NumFrames 4 but the file has 3 data rows"));
  EXPECT_THAT(error_for("Units\t", "Unit\t"), HasSubstr("b.trc line 2: the TRC header has no 'Units' key"));
  EXPECT_THAT(ErrorOf([&] { ReadTrc(dir / "absent.trc"); }), HasSubstr("absent.trc"));
}

// An infinite coordinate is no gap (a TRC's gap is an empty cell or NaN): an error naming the file,
// line, column and marker, where it used to be dropped without a word. NaN stays a gap.
TEST(Trc, InfiniteCoordinateIsNamedNotDropped) {
  for (const char* inf : {"inf", "-inf", "Infinity", "+INF"}) {
    std::string text = SmallTrcText();
    Replace(&text, "2\t0.01\t1\t2\t3\t4\t5\t6", std::string("2\t0.01\t1\t2\t3\t4\t") + inf + "\t6");
    const std::string error = ErrorOf([&] { ParseTrc(text, "lab/inf.trc"); });
    EXPECT_THAT(error, HasSubstr(std::string("lab/inf.trc line 8, column 7 (B Y): '") + inf +
                                 "' is not a finite coordinate"));
    EXPECT_THAT(error, HasSubstr("empty cell or NaN")) << inf;
  }
  std::string text = SmallTrcText();
  Replace(&text, "2\t0.01\t1\t2\t3\t4\t5\t6", "2\t0.01\t1\t2\t3\t4\tNaN\t6");
  EXPECT_FALSE(ParseTrc(text, "nan.trc").IsValid(1, 1));
}

// A coordinate beyond 1e4 m once the unit is applied is no marker position: an error naming the file,
// line, column, marker and value (1e300 used to reach the IK); 9e6 mm (9 km) is still read.
TEST(Trc, ImplausibleCoordinateIsNamed) {
  for (const char* value : {"1e300", "-1e300", "1.1e7"}) {
    std::string text = SmallTrcText();
    Replace(&text, "2\t0.01\t1\t2\t3\t4\t5\t6", std::string("2\t0.01\t1\t2\t3\t4\t") + value + "\t6");
    EXPECT_THAT(ErrorOf([&] { ParseTrc(text, "lab/far.trc"); }),
                HasSubstr(std::string("lab/far.trc line 8, column 7 (B Y): coordinate '") + value + "' (mm) is"));
  }
  std::string text = SmallTrcText();
  Replace(&text, "2\t0.01\t1\t2\t3\t4\t5\t6", "2\t0.01\t1\t2\t3\t4\t9e6\t6");
  EXPECT_NEAR(ParseTrc(text, "near.trc").Position(1, 1).z(), 9000.0, 1e-9);
}

// NumFrames that disagrees with the rows names what the user can do, not a reader option the tools do
// not offer.
TEST(Trc, HeaderThatContradictsTheRowsNamesTheCorrection) {
  std::string frames = SmallTrcText();
  Replace(&frames, "100\t100\t3", "100\t100\t4");
  const std::string frames_error = ErrorOf([&] { ParseTrc(frames, "lab/frames.trc"); });
  EXPECT_THAT(frames_error, HasSubstr("correct NumFrames on line 3 to 3"));
  EXPECT_THAT(frames_error, Not(HasSubstr("require_header_frame_count")));
}

// Time that repeats or runs backwards is an error naming the line and both times (and the line of the
// earlier one), not a recording whose frames are out of order.
TEST(Trc, TimeThatRepeatsOrRunsBackwardsNamesTheLinesAndTimes) {
  std::string back = SmallTrcText();
  Replace(&back, "3\t0.02\t", "3\t0.005\t");
  EXPECT_THAT(ErrorOf([&] { ParseTrc(back, "lab/back.trc"); }),
              HasSubstr("lab/back.trc line 9, column 2 (Time): time 0.005 s does not follow the time 0.01 s of line 8 "
                        "(running backwards)"));
  std::string repeated = SmallTrcText();
  Replace(&repeated, "2\t0.01\t", "2\t0.00\t");
  EXPECT_THAT(ErrorOf([&] { ParseTrc(repeated, "lab/repeated.trc"); }),
              HasSubstr("lab/repeated.trc line 8, column 2 (Time): time 0.00 s does not follow the time 0 s of line 7 "
                        "(repeated)"));
}

// A file without frames says so (it used to read as a recording whose markers matched no marker set).
TEST(Trc, FileWithoutFramesSaysSo) {
  const fs::path dir = TempDir("no_frames");
  std::string text = SmallTrcText();
  Replace(&text, "100\t100\t3\t2", "100\t100\t0\t2");
  text = text.substr(0, text.find("1\t0.00"));
  WriteBytes(dir / "empty.trc", text);
  EXPECT_THAT(ErrorOf([&] { ReadMarkerRecording(dir / "empty.trc"); }),
              HasSubstr((dir / "empty.trc").string() + ": has no frames: no data row follows the header (NumFrames 0)"));
}

// ParseTrc (the text already read) gives the same messages as ReadTrc, naming the source it is given
// with the line: what ReadTrc says of a file, ParseTrc says of the same text.
TEST(Trc, TextReaderNamesTheSourceAndLineInErrors) {
  std::string ragged = SmallTrcText();
  Replace(&ragged, "2\t0.01\t1\t2\t3\t4\t5\t6", "2\t0.01\t1\t2\t3\t4\t5");
  EXPECT_THAT(ErrorOf([&] { ParseTrc(ragged, "lab/ragged.trc"); }),
              HasSubstr("lab/ragged.trc line 8: ragged row: 7 cells, expected 8"));
  std::string not_trc = SmallTrcText();
  Replace(&not_trc, "PathFileType", "Path");
  EXPECT_THAT(ErrorOf([&] { ParseTrc(not_trc, "b.trc"); }), HasSubstr("b.trc line 1: not a TRC file"));
  EXPECT_THAT(ErrorOf([&] { ParseMarkerRecording(ragged, "lab/ragged.trc"); }),
              HasSubstr("lab/ragged.trc line 8: ragged row"));
  EXPECT_THAT(ErrorOf([&] { ParseMarkerRecording(SmallTrcText(), "lab/walk.csv"); }),
              HasSubstr("lab/walk.csv: unknown marker file extension '.csv'"));
  const MarkerRecording r = ParseTrc(SmallTrcText(), "lab/small.trc");
  EXPECT_EQ(r.source(), fs::path("lab/small.trc"));
  EXPECT_EQ(r.NumFrames(), 3);
}

// ReadMarkerRecording's SHA-256 is of the bytes parsed: for a fixed text, the digest `sha256sum` (GNU
// coreutils) prints for those bytes; the file is opened once.
TEST(Trc, ReadMarkerRecordingHashesTheBytesItParsed) {
  const fs::path dir = TempDir("hash");
  WriteBytes(dir / "small.trc", SmallTrcText());
  FileOpenCounter opens({dir / "small.trc"});
  std::string sha256;
  const MarkerRecording r = ReadMarkerRecording(dir / "small.trc", {}, &sha256);
  EXPECT_EQ(r.NumFrames(), 3);
  // printf '<SmallTrcText()>' | sha256sum
  EXPECT_EQ(sha256, "0ecdc40b5efc914818db7f0795b012971e4dae7dda224f5fbbc6a039bbd4d96f");
  ASSERT_TRUE(opens.ok()) << "inotify unavailable: the count of opens cannot be checked";
  EXPECT_EQ(opens.Opens(dir / "small.trc"), 1);
}

// Every field of two recordings, numbers bit for bit (NaN where a sample is missing included).
void ExpectIdenticalRecordings(const MarkerRecording& a, const MarkerRecording& b) {
  const auto same_bits = [](double x, double y) { return std::memcmp(&x, &y, sizeof(double)) == 0; };
  ASSERT_EQ(a.marker_names(), b.marker_names());
  ASSERT_EQ(a.NumFrames(), b.NumFrames());
  EXPECT_TRUE(same_bits(a.frame_rate(), b.frame_rate()));
  EXPECT_EQ(a.frame_numbers(), b.frame_numbers());
  int differing = 0;
  for (int f = 0; f < a.NumFrames(); ++f) {
    differing += !same_bits(a.Time(f), b.Time(f));
    for (int m = 0; m < a.NumMarkers(); ++m) {
      differing += a.IsValid(f, m) != b.IsValid(f, m);
      for (int k = 0; k < 3; ++k) differing += !same_bits(a.Position(f, m)[k], b.Position(f, m)[k]);
    }
  }
  EXPECT_EQ(differing, 0);
  ASSERT_EQ(a.non_marker_points().size(), b.non_marker_points().size());
  for (size_t i = 0; i < a.non_marker_points().size(); ++i) {
    const NonMarkerPoint& p = a.non_marker_points()[i];
    const NonMarkerPoint& q = b.non_marker_points()[i];
    EXPECT_EQ(p.name, q.name);
    EXPECT_EQ(p.kind, q.kind);
    EXPECT_EQ(p.units, q.units);
    ASSERT_EQ(p.values.size(), q.values.size()) << p.name;
    for (size_t f = 0; f < p.values.size(); ++f) {
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(same_bits(p.values[f][k], q.values[f][k])) << p.name << " " << f;
    }
  }
  ASSERT_EQ(a.events().size(), b.events().size());
  for (size_t i = 0; i < a.events().size(); ++i) {
    EXPECT_EQ(a.events()[i].label, b.events()[i].label);
    EXPECT_EQ(a.events()[i].context, b.events()[i].context);
    EXPECT_TRUE(same_bits(a.events()[i].time, b.events()[i].time));
  }
  EXPECT_EQ(a.source(), b.source());
  EXPECT_EQ(a.source_format(), b.source_format());
  EXPECT_EQ(a.source_units(), b.source_units());
  EXPECT_EQ(a.source_up_axis(), b.source_up_axis());
  EXPECT_EQ(a.skipped_analog_channels(), b.skipped_analog_channels());
  EXPECT_TRUE(same_bits(a.skipped_analog_rate(), b.skipped_analog_rate()));
  EXPECT_EQ(a.metadata(), b.metadata());
  EXPECT_EQ(a.subject_measurements(), b.subject_measurements());
}

// The readers from bytes give, on real files of ../shared/data/mocap (a TRC, a C3D with gaps and one
// with angles and events), exactly the recordings the readers from paths give; the SHA-256
// ReadMarkerRecording gives is the file's: the prefix SOURCES.md lists for it (computed where the file
// was fetched) and Sha256OfFile's.
TEST(Trc, BytesReadersGiveWhatThePathReadersGiveOnRealFiles) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  struct File {
    const char* path;
    const char* sha256_prefix;  // SOURCES.md, "sha256 (first 16 hex)"
  };
  for (const File& file : {File{"opensim_subject01_walk/subject01_walk1.trc", "b7ff1d0fee39a6b0"},
                           File{"opensim_core_c3d_walking2/walking2.c3d", "8a901aef848b2a11"},
                           File{"vicon_pig_flatFoot/PiG_Motion3_FF.c3d", "b1a6acb79aa4911a"}}) {
    SCOPED_TRACE(file.path);
    const fs::path path = mocap / file.path;
    const std::string bytes = ReadBytes(path);
    std::string sha256;
    const MarkerRecording by_path = ReadMarkerRecording(path, {}, &sha256);
    EXPECT_EQ(sha256.substr(0, 16), file.sha256_prefix);
    EXPECT_EQ(sha256, Sha256OfFile(path));
    ExpectIdenticalRecordings(by_path, ParseMarkerRecording(bytes, path));
    if (path.extension() == ".trc") {
      ExpectIdenticalRecordings(ReadTrc(path), ParseTrc(bytes, path));
    } else {
      ExpectIdenticalRecordings(ReadC3d(path), ParseC3d(bytes, path));
      // A truncated copy in memory: the message names the source and the byte offset.
      const std::string error = ErrorOf([&] { ParseMarkerRecording(bytes.substr(0, bytes.size() - 5000), "cut.c3d"); });
      EXPECT_THAT(error, HasSubstr("cut.c3d byte offset "));
      EXPECT_THAT(error, HasSubstr("truncated C3D file"));
    }
  }
  // The C3D one has what a TRC lacks, so the comparison covers it.
  const MarkerRecording pig = ReadC3d(mocap / "vicon_pig_flatFoot/PiG_Motion3_FF.c3d");
  EXPECT_FALSE(pig.non_marker_points().empty());
  EXPECT_FALSE(pig.events().empty());
  EXPECT_GT(ReadC3d(mocap / "opensim_core_c3d_walking2/walking2.c3d").NumMissingSamples(), 0);
}

TEST(Trc, WriterRejectsBadRecordingsAndWritesNothing) {
  const fs::path dir = TempDir("bad_write");
  MarkerRecording tab({"with\ttab"}, 100.0, 1);
  EXPECT_THAT(ErrorOf([&] { WriteTrc(dir / "tab.trc", tab); }), HasSubstr("cannot be written"));
  MarkerRecording no_rate({"A"}, 0.0, 1);
  EXPECT_THAT(ErrorOf([&] { WriteTrc(dir / "rate.trc", no_rate); }), HasSubstr("frame rate"));
  MarkerRecording bad_time({"A"}, 100.0, 2);
  bad_time.SetTime(1, kNaN);
  EXPECT_THAT(ErrorOf([&] { WriteTrc(dir / "time.trc", bad_time); }), HasSubstr("non-finite time"));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(MarkerRecording, LooksUpByNameAndRejectsDuplicates) {
  const MarkerRecording r = SmallRecording();
  EXPECT_EQ(r.MarkerIndex("B.knee"), 1);
  EXPECT_EQ(r.MarkerIndex("b.knee"), -1);  // exact names; aliases belong to the marker sets
  EXPECT_THAT(ErrorOf([&] { r.RequireMarker("RASI"); }), HasSubstr("no marker named 'RASI' (markers present: A B.knee c_3)"));
  EXPECT_THAT(ErrorOf([] { MarkerRecording({"A", "A"}, 1.0, 1); }), HasSubstr("appears twice"));
  EXPECT_EQ(r.NumValidFrames(1), 3);
  EXPECT_EQ(StringToUpAxis("Z"), UpAxis::kZ);
  EXPECT_EQ(UpAxisToString(UpAxis::kAuto), "auto");
  EXPECT_EQ(StringToUpAxis(" y "), UpAxis::kY);
  EXPECT_THAT(ErrorOf([] { StringToUpAxis("x"); }), HasSubstr("up_axis: unknown up axis 'x'. Use one of: auto, y, z"));
  EXPECT_EQ(StringToLengthUnit(" Millimeters"), LengthUnit::kMillimetre);
  EXPECT_EQ(StringToLengthUnit("METRES"), LengthUnit::kMetre);
  EXPECT_EQ(LengthUnitToString(LengthUnit::kCentimetre), "cm");
  EXPECT_EQ(StringToPointKind("Angle"), PointKind::kAngle);
  EXPECT_THAT(ErrorOf([] { StringToPointKind("torque"); }), HasSubstr("unknown point kind 'torque'. Use one of: marker, angle"));
  EXPECT_EQ(StringToPointKind(PointKindToString(PointKind::kPower)), PointKind::kPower);
  // The Y-up rotation is proper (det +1) and maps file y to world z.
  const Eigen::Matrix3d R = WorldFromFileAxes(UpAxis::kY);
  EXPECT_DOUBLE_EQ(R.determinant(), 1.0);
  EXPECT_TRUE((R * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ()));
}

TEST(Recording, FormatNamesRoundTrip) {
  test::ExpectEnumNamesRoundTrip({RecordingFormat::kUnknown, RecordingFormat::kTrc, RecordingFormat::kC3d},
                                 RecordingFormatToString, StringToRecordingFormat);
}

}  // namespace
}  // namespace legtrack
