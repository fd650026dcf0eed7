#include "capture/c3d.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "capture/recording_io.h"
#include "capture/trc.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::ErrorOf;
using ::legtrack::test::ReadBytes;
using ::legtrack::test::TempDir;
using ::legtrack::test::WriteBytes;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------------------
// A small C3D writer for synthetic files (tests only): every processor type, integer and float storage,
// analog words, LABELS2, events, locked parameters.

class C3dBuilder {
 public:
  struct Sample {
    double x = 0, y = 0, z = 0;
    bool valid = true;
  };

  C3dProcessor processor = C3dProcessor::kIntel;
  bool float_storage = true;
  double scale = 0.1;  // |POINT:SCALE|
  double rate = 100.0;
  int first_frame = 1;
  int num_frames = 3;
  std::vector<std::string> labels = {"A", "B"};
  int labels_in_first_parameter = 255;  // the rest go to LABELS2
  std::vector<std::string> angles;       // POINT:ANGLES
  std::string units = "mm";
  std::string y_screen = "+Z";
  int analog_channels = 0;
  int analog_samples = 0;
  bool write_trial_fields = false;
  bool write_point_frames = true;
  std::vector<std::pair<std::string, double>> events;  // label, seconds
  std::function<Sample(int frame, int point)> sample = [](int f, int p) {
    return Sample{10.0 * p + f, -20.0 * p + 0.5 * f, 1000.0 + p - f, true};
  };

  std::string Build() const {
    // Parameter section.
    std::string params;
    params += char(1);
    params += char(0x50);
    params += char(0);  // block count, patched below
    params += char(static_cast<int>(processor));
    AddGroup(&params, 1, "POINT");
    AddGroup(&params, 2, "ANALOG");
    AddGroup(&params, 3, "TRIAL");
    AddGroup(&params, 4, "EVENT");
    const int num_points = static_cast<int>(labels.size());
    AddInt16(&params, 1, "USED", {num_points}, true);
    if (write_point_frames) AddInt16(&params, 1, "FRAMES", {num_frames & 0xffff});
    AddFloat(&params, 1, "SCALE", {float_storage ? -scale : scale});
    AddFloat(&params, 1, "RATE", {rate});
    const size_t data_start_position = params.size();
    AddInt16(&params, 1, "DATA_START", {0});
    AddChars(&params, 1, "UNITS", {units});
    AddChars(&params, 1, "Y_SCREEN", {y_screen});
    const int n1 = std::min<int>(num_points, labels_in_first_parameter);
    AddChars(&params, 1, "LABELS", std::vector<std::string>(labels.begin(), labels.begin() + n1), 12);
    if (n1 < num_points) {
      AddChars(&params, 1, "LABELS2", std::vector<std::string>(labels.begin() + n1, labels.end()), 12);
    }
    if (!angles.empty()) {
      AddChars(&params, 1, "ANGLES", angles, 12);
      AddChars(&params, 1, "ANGLE_UNITS", {"deg"});
    }
    AddInt16(&params, 2, "USED", {analog_channels});
    AddFloat(&params, 2, "RATE", {rate * analog_samples});
    if (write_trial_fields) {
      const int last = first_frame + num_frames - 1;
      AddInt16(&params, 3, "ACTUAL_START_FIELD", {first_frame & 0xffff, first_frame >> 16});
      AddInt16(&params, 3, "ACTUAL_END_FIELD", {last & 0xffff, last >> 16});
    }
    if (!events.empty()) {
      std::vector<double> times;
      std::vector<std::string> event_labels, contexts;
      for (const auto& [label, t] : events) {
        times.push_back(std::floor(t / 60));
        times.push_back(t - 60 * std::floor(t / 60));
        event_labels.push_back(label);
        contexts.push_back("Left");
      }
      AddInt16(&params, 4, "USED", {static_cast<int>(events.size())});
      AddFloat(&params, 4, "TIMES", times, {2, static_cast<int>(events.size())});
      AddChars(&params, 4, "LABELS", event_labels, 12);
      AddChars(&params, 4, "CONTEXTS", contexts, 5);
    }
    // Terminator: a record with a zero name length.
    params += char(0);
    params += char(0);
    const int parameter_blocks = static_cast<int>((params.size() + 511) / 512);
    params.resize(parameter_blocks * 512, '\0');
    params[2] = static_cast<char>(parameter_blocks);
    const int data_start = 2 + parameter_blocks;
    PutU16(&params, data_start_position + 6 + std::string("DATA_START").size(), data_start);

    // Header.
    std::string header(512, '\0');
    header[0] = 2;
    header[1] = 0x50;
    const int analog_words = analog_channels * analog_samples;
    PutU16(&header, 2, num_points);
    PutU16(&header, 4, analog_words);
    PutU16(&header, 6, first_frame & 0xffff);
    PutU16(&header, 8, (first_frame + num_frames - 1) & 0xffff);
    PutF32(&header, 12, float_storage ? -scale : scale);
    PutU16(&header, 16, data_start);
    PutU16(&header, 18, analog_samples);
    PutF32(&header, 20, rate);

    // Data.
    const size_t word = float_storage ? 4 : 2;
    std::string data(static_cast<size_t>(num_frames) * (4 * num_points + analog_words) * word, '\0');
    size_t o = 0;
    for (int f = 0; f < num_frames; ++f) {
      for (int p = 0; p < num_points; ++p) {
        const Sample s = sample(f, p);
        const double v[4] = {s.x, s.y, s.z, s.valid ? 2.0 : -1.0};
        for (int k = 0; k < 4; ++k) {
          if (float_storage) {
            PutF32(&data, o, v[k]);
          } else {
            PutU16(&data, o, static_cast<uint16_t>(static_cast<int16_t>(k < 3 ? std::lround(v[k] / scale) : v[k])));
          }
          o += word;
        }
      }
      for (int a = 0; a < analog_words; ++a) {  // distinctive analog values that must be skipped
        if (float_storage) PutF32(&data, o, 7777.0 + a);
        else PutU16(&data, o, static_cast<uint16_t>(-12345));
        o += word;
      }
    }
    std::string file = header + params + data;
    file.resize((file.size() + 511) / 512 * 512, '\0');
    return file;
  }

 private:
  void PutU16(std::string* s, size_t at, int value) const {
    const uint16_t v = static_cast<uint16_t>(value);
    if (s->size() < at + 2) s->resize(at + 2, '\0');
    if (processor == C3dProcessor::kMips) {
      (*s)[at] = static_cast<char>(v >> 8);
      (*s)[at + 1] = static_cast<char>(v & 0xff);
    } else {
      (*s)[at] = static_cast<char>(v & 0xff);
      (*s)[at + 1] = static_cast<char>(v >> 8);
    }
  }
  void PutF32(std::string* s, size_t at, double value) const {
    if (s->size() < at + 4) s->resize(at + 4, '\0');
    const float f = static_cast<float>(value);
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    unsigned char b[4];
    if (processor == C3dProcessor::kIntel) {
      for (int i = 0; i < 4; ++i) b[i] = static_cast<unsigned char>(bits >> (8 * i));
    } else if (processor == C3dProcessor::kMips) {
      for (int i = 0; i < 4; ++i) b[i] = static_cast<unsigned char>(bits >> (8 * (3 - i)));
    } else {
      // VAX F-float: value = 0.1f x 2^(e-128); IEEE = 1.f x 2^(E-127), so e = E + 2 with the same fraction.
      uint32_t word0 = 0, word1 = 0;
      if (f != 0.0f) {
        const uint32_t sign = bits >> 31;
        const uint32_t exponent = ((bits >> 23) & 0xff) + 2;
        const uint32_t fraction = bits & 0x7fffff;
        word0 = (sign << 15) | (exponent << 7) | (fraction >> 16);
        word1 = fraction & 0xffff;
      }
      b[0] = static_cast<unsigned char>(word0 & 0xff);
      b[1] = static_cast<unsigned char>(word0 >> 8);
      b[2] = static_cast<unsigned char>(word1 & 0xff);
      b[3] = static_cast<unsigned char>(word1 >> 8);
    }
    for (int i = 0; i < 4; ++i) (*s)[at + i] = static_cast<char>(b[i]);
  }
  void AddRecordHead(std::string* s, int id, const std::string& name, bool locked) const {
    *s += static_cast<char>(locked ? -static_cast<int>(name.size()) : static_cast<int>(name.size()));
    *s += static_cast<char>(id);
    *s += name;
  }
  void AddGroup(std::string* s, int id, const std::string& name) const {
    AddRecordHead(s, -id, name, false);
    const size_t at = s->size();
    PutU16(s, at, 2 + 1);  // offset word + description length byte
    *s += char(0);          // empty description
  }
  void AddParameter(std::string* s, int group, const std::string& name, int type, const std::vector<int>& dims,
                    const std::string& data, bool locked = false) const {
    AddRecordHead(s, group, name, locked);
    const size_t at = s->size();
    PutU16(s, at, static_cast<int>(2 + 2 + dims.size() + data.size() + 1));
    *s += static_cast<char>(type);
    *s += static_cast<char>(dims.size());
    for (int d : dims) *s += static_cast<char>(d);
    *s += data;
    *s += char(0);  // empty description
  }
  void AddInt16(std::string* s, int group, const std::string& name, const std::vector<int>& values,
                bool locked = false) const {
    std::string data;
    for (size_t i = 0; i < values.size(); ++i) PutU16(&data, 2 * i, values[i]);
    AddParameter(s, group, name, 2, values.size() == 1 ? std::vector<int>{} : std::vector<int>{int(values.size())},
                 data, locked);
  }
  void AddFloat(std::string* s, int group, const std::string& name, const std::vector<double>& values,
                std::vector<int> dims = {}) const {
    std::string data;
    for (size_t i = 0; i < values.size(); ++i) PutF32(&data, 4 * i, values[i]);
    if (dims.empty() && values.size() != 1) dims = {static_cast<int>(values.size())};
    AddParameter(s, group, name, 4, dims, data);
  }
  void AddChars(std::string* s, int group, const std::string& name, const std::vector<std::string>& values,
                int width = 0) const {
    if (width == 0) {  // one string, one dimension
      AddParameter(s, group, name, -1, {static_cast<int>(values[0].size())}, values[0]);
      return;
    }
    std::string data;
    for (const auto& v : values) data += (v + std::string(width, ' ')).substr(0, width);
    AddParameter(s, group, name, -1, {width, static_cast<int>(values.size())}, data);
  }
};

MarkerRecording Parse(const std::string& bytes, const C3dReadOptions& options = {}) {
  return ParseC3d(bytes, "synthetic.c3d", options);
}

// The synthetic sample in metres, world frame (Z up: unchanged).
Eigen::Vector3d Expected(const C3dBuilder& b, int f, int p) {
  const auto s = b.sample(f, p);
  return Eigen::Vector3d(static_cast<float>(s.x), static_cast<float>(s.y), static_cast<float>(s.z)) * 0.001;
}

TEST(C3dSynthetic, FloatDataReadsForEveryProcessorType) {
  for (C3dProcessor processor : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kMips}) {
    SCOPED_TRACE(C3dProcessorToString(processor));
    C3dBuilder b;
    b.processor = processor;
    b.analog_channels = 3;
    b.analog_samples = 4;
    const MarkerRecording r = Parse(b.Build());
    ASSERT_EQ(r.NumFrames(), 3);
    ASSERT_EQ(r.marker_names(), (std::vector<std::string>{"A", "B"}));
    EXPECT_EQ(r.frame_rate(), 100.0);
    EXPECT_EQ(r.metadata().at("c3d.processor"), C3dProcessorToString(processor));
    EXPECT_EQ(r.metadata().at("c3d.storage"), "float");
    EXPECT_EQ(r.skipped_analog_channels(), 3);
    EXPECT_EQ(r.skipped_analog_rate(), 400.0);
    for (int f = 0; f < 3; ++f) {
      for (int p = 0; p < 2; ++p) {
        ASSERT_TRUE(r.IsValid(f, p));
        EXPECT_EQ(r.Position(f, p), Expected(b, f, p)) << "frame " << f << " point " << p;
      }
    }
  }
}

TEST(C3dSynthetic, IntegerDataIsScaledForEveryProcessorType) {
  for (C3dProcessor processor : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kMips}) {
    SCOPED_TRACE(C3dProcessorToString(processor));
    C3dBuilder b;
    b.processor = processor;
    b.float_storage = false;
    b.scale = 0.25;  // exact in binary
    b.analog_channels = 2;
    b.analog_samples = 5;
    const MarkerRecording r = Parse(b.Build());
    EXPECT_EQ(r.metadata().at("c3d.storage"), "integer");
    for (int f = 0; f < 3; ++f) {
      for (int p = 0; p < 2; ++p) {
        EXPECT_TRUE(r.Position(f, p).isApprox(Expected(b, f, p), 1e-12)) << r.Position(f, p).transpose();
      }
    }
  }
}

TEST(C3dSynthetic, NegativeResidualMarksAGapInBothStorages) {
  for (bool float_storage : {true, false}) {
    C3dBuilder b;
    b.float_storage = float_storage;
    b.sample = [](int f, int p) { return C3dBuilder::Sample{1.0 + f, 2.0, 3.0 + p, !(f == 1 && p == 0)}; };
    const MarkerRecording r = Parse(b.Build());
    EXPECT_FALSE(r.IsValid(1, 0));
    EXPECT_TRUE(std::isnan(r.Position(1, 0).x()));
    EXPECT_TRUE(r.IsValid(1, 1));
    EXPECT_EQ(r.NumMissingSamples(), 1);
  }
}

TEST(C3dSynthetic, LabelsContinueInLabels2AndAnglesAreKeptApart) {
  C3dBuilder b;
  b.labels = {"LASI", "RASI", "LKNE", "RKneeAngles", "RKNE"};
  b.labels_in_first_parameter = 3;
  b.angles = {"RKneeAngles"};
  const MarkerRecording r = Parse(b.Build());
  EXPECT_EQ(r.marker_names(), (std::vector<std::string>{"LASI", "RASI", "LKNE", "RKNE"}));
  const NonMarkerPoint* knee = r.FindNonMarkerPoint("RKneeAngles");
  ASSERT_NE(knee, nullptr);
  EXPECT_EQ(knee->kind, PointKind::kAngle);
  EXPECT_EQ(knee->units, "deg");
  // Raw file values, no unit or axis change.
  EXPECT_EQ(knee->values[2], Eigen::Vector3d(32.0, -59.0, 1001.0));
  // RKNE is point 5: its data come after the angle's.
  EXPECT_EQ(r.Position(1, r.RequireMarker("RKNE")), Expected(b, 1, 4));
  C3dReadOptions markers_only;
  markers_only.keep_non_marker_points = false;
  EXPECT_TRUE(Parse(b.Build(), markers_only).non_marker_points().empty());
}

TEST(C3dSynthetic, FrameCountsAbove32767And65535) {
  C3dBuilder b;
  b.labels = {"A"};
  b.float_storage = false;
  b.scale = 1.0;
  b.sample = [](int f, int) { return C3dBuilder::Sample{static_cast<double>(f % 1000), 0.0, 1.0, true}; };
  // 40000 frames: POINT:FRAMES and the header's frame words only make sense read unsigned.
  b.first_frame = 20000;
  b.num_frames = 40000;
  MarkerRecording r = Parse(b.Build());
  EXPECT_EQ(r.NumFrames(), 40000);
  EXPECT_EQ(r.frame_numbers().front(), 20000);
  EXPECT_EQ(r.frame_numbers().back(), 59999);
  EXPECT_NEAR(r.Position(39999, 0).x(), 0.999, 1e-12);
  // 70000 frames: only TRIAL:ACTUAL_START_FIELD / ACTUAL_END_FIELD (32-bit) can say so.
  b.first_frame = 1;
  b.num_frames = 70000;
  b.write_trial_fields = true;
  r = Parse(b.Build());
  EXPECT_EQ(r.NumFrames(), 70000);
  EXPECT_NEAR(r.Position(69999, 0).x(), 0.999, 1e-12);
  EXPECT_NEAR(r.times().back(), 699.99, 1e-9);
}

TEST(C3dSynthetic, UpAxisFollowsYScreenUnlessGiven) {
  C3dBuilder b;
  b.y_screen = "+Y";
  const MarkerRecording y_up = Parse(b.Build());
  EXPECT_EQ(y_up.source_up_axis(), UpAxis::kY);
  EXPECT_TRUE(y_up.Position(1, 1).isApprox(WorldFromFileAxes(UpAxis::kY) * Expected(b, 1, 1)));
  C3dReadOptions z_up;
  z_up.up_axis = UpAxis::kZ;
  EXPECT_EQ(Parse(b.Build(), z_up).Position(1, 1), Expected(b, 1, 1));
}

TEST(C3dSynthetic, EventsMoveOntoTheRecordingClock) {
  C3dBuilder b;
  b.first_frame = 101;  // t = 1.00 s on the file's clock
  b.events = {{"Foot Strike", 1.02}, {"Foot Off", 61.5}};
  const MarkerRecording r = Parse(b.Build());
  ASSERT_EQ(r.events().size(), 2u);
  EXPECT_EQ(r.events()[0].label, "Foot Strike");
  EXPECT_EQ(r.events()[0].context, "Left");
  EXPECT_NEAR(r.events()[0].time, 0.02, 1e-6);
  EXPECT_NEAR(r.events()[1].time, 60.5, 1e-5);
}

TEST(C3dSynthetic, InconsistentOrUnknownFieldsAreClearErrors) {
  C3dBuilder b;
  b.units = "inch";
  EXPECT_THAT(ErrorOf([&] { Parse(b.Build()); }), HasSubstr("synthetic.c3d (POINT:UNITS): unknown units 'inch'. Use one of: mm"));
  b.units = "m";
  EXPECT_NEAR(Parse(b.Build()).Position(0, 0).z(), 1000.0, 1e-9);
  b.labels = {"A", "A"};
  EXPECT_THAT(ErrorOf([&] { Parse(b.Build()); }), HasSubstr("marker name 'A' appears twice"));
  // Analog words in the header that disagree with ANALOG:USED x samples.
  C3dBuilder analog;
  analog.analog_channels = 2;
  analog.analog_samples = 2;
  std::string bytes = analog.Build();
  bytes[4] = 5;  // header word 3 (little-endian low byte)
  EXPECT_THAT(ErrorOf([&] { Parse(bytes); }), HasSubstr("analog words per frame, but the header says 5"));
}

// A C3D without frames says so where the recording is read (it used to read as markers that match no
// marker set).
TEST(C3dSynthetic, FileWithoutFramesSaysSo) {
  C3dBuilder b;
  b.num_frames = 0;
  EXPECT_THAT(ErrorOf([&] { ParseMarkerRecording(b.Build(), "lab/empty.c3d"); }),
              HasSubstr("lab/empty.c3d: has no frames (its frame range is empty)"));
}

// A sample whose residual says valid but whose coordinates are infinite is read as a gap, and counted
// in a warning naming the first (marker and frame), not dropped without a word.
TEST(C3dSynthetic, InfiniteSampleMarkedValidIsAGapWithAWarning) {
  C3dBuilder b;
  b.sample = [](int f, int p) {
    C3dBuilder::Sample s{10.0 * p + f, 1.0, 1000.0, true};
    if (p == 1 && f >= 1) s.y = std::numeric_limits<double>::infinity();
    return s;
  };
  testing::internal::CaptureStderr();
  const MarkerRecording r = Parse(b.Build());
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(r.IsValid(0, 1));
  EXPECT_FALSE(r.IsValid(1, 1));
  EXPECT_FALSE(r.IsValid(2, 1));
  EXPECT_THAT(log, HasSubstr("synthetic.c3d: 2 point samples marked valid with an infinite or NaN coordinate (first: B in "
                             "frame 2) read as gaps"));
}

// ---------------------------------------------------------------------------------------------------------
// Corrupt files: always an InputError with the byte offset, never a crash (the sanitizer build checks reads).

TEST(C3dCorrupt, EveryTruncationIsAnInputError) {
  C3dBuilder b;
  b.analog_channels = 1;
  b.analog_samples = 2;
  const std::string bytes = b.Build();
  int errors = 0;
  for (size_t length = 0; length < bytes.size(); length += 7) {
    const std::string cut = bytes.substr(0, length);
    try {
      Parse(cut);
    } catch (const InputError& e) {
      ++errors;
      EXPECT_THAT(e.what(), HasSubstr("synthetic.c3d"));
      continue;
    }
    // A cut only inside the zero padding after the last frame may still parse.
    EXPECT_GT(length, bytes.size() - 512) << "a truncated file parsed: " << length << " of " << bytes.size();
  }
  EXPECT_GT(errors, 0);
}

TEST(C3dCorrupt, RandomByteDamageNeverCrashes) {
  C3dBuilder b;
  b.labels = {"A", "B", "C", "AngleX"};
  b.angles = {"AngleX"};
  b.events = {{"Foot Strike", 0.01}};
  const std::string good = b.Build();
  std::mt19937 rng(12345);
  std::uniform_int_distribution<size_t> where(0, 3 * 512);  // header and parameter section
  std::uniform_int_distribution<int> value(0, 255);
  int parsed = 0, rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bad = good;
    const int flips = 1 + trial % 4;
    for (int k = 0; k < flips; ++k) bad[std::min(where(rng), bad.size() - 1)] = static_cast<char>(value(rng));
    try {
      Parse(bad);
      ++parsed;
    } catch (const InputError&) {
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 0);
  EXPECT_GT(parsed, 0);
}

// ---------------------------------------------------------------------------------------------------------
// The real files in ../shared/data/mocap.

TEST(C3dReal, Walking2MatchesTheTrcOpenSimWroteFromIt) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const MarkerRecording c3d = ReadC3d(mocap / "opensim_core_c3d_walking2/walking2.c3d");
  EXPECT_EQ(c3d.NumFrames(), 1249);
  EXPECT_EQ(c3d.frame_rate(), 250.0);
  EXPECT_EQ(c3d.NumMarkers(), 44);
  EXPECT_EQ(c3d.source_up_axis(), UpAxis::kZ);  // POINT:Y_SCREEN "+Z"
  EXPECT_EQ(c3d.source_units(), LengthUnit::kMillimetre);
  EXPECT_EQ(c3d.metadata().at("c3d.processor"), "intel");
  EXPECT_EQ(c3d.metadata().at("c3d.storage"), "float");
  EXPECT_EQ(c3d.metadata().at("subjects"), "Treadmill");
  EXPECT_EQ(c3d.skipped_analog_channels(), 12);
  EXPECT_EQ(c3d.skipped_analog_rate(), 2000.0);
  EXPECT_TRUE(c3d.non_marker_points().empty());

  // OpenSim wrote the TRC in the C3D's own Z-up lab frame (not rotated into its Y-up ground), with the
  // POINT:LABELS names in file order, every 10th frame plus the last, 5 significant digits, NaN for invalid
  // samples.
  TrcReadOptions as_written;
  as_written.up_axis = UpAxis::kZ;
  const MarkerRecording trc = ReadTrc(mocap / "opensim_core_c3d_walking2/std_walking2_markers.trc", as_written);
  ASSERT_EQ(trc.marker_names(), c3d.marker_names());
  ASSERT_EQ(trc.NumFrames(), 126);
  int compared = 0;
  double worst_ratio = 0;  // |difference| / half a unit in the 5th significant digit
  for (int row = 0; row < trc.NumFrames(); ++row) {
    const int frame = static_cast<int>(std::lround(trc.Time(row) * 250.0));
    // Every 10th frame (0, 10, ..., 1240), then the last frame (1248, t = 4.992 s).
    ASSERT_EQ(frame, row + 1 < trc.NumFrames() ? 10 * row : 1248);
    EXPECT_NEAR(c3d.Time(frame), trc.Time(row), 1e-12);
    for (int m = 0; m < trc.NumMarkers(); ++m) {
      ASSERT_EQ(c3d.IsValid(frame, m), trc.IsValid(row, m)) << "row " << row << " " << trc.marker_names()[m];
      if (!trc.IsValid(row, m)) continue;
      for (int k = 0; k < 3; ++k) {
        const double printed_mm = trc.Position(row, m)[k] * 1000.0;
        const double read_mm = c3d.Position(frame, m)[k] * 1000.0;
        const double half_digit = 0.5 * std::pow(10.0, std::floor(std::log10(std::fabs(printed_mm))) - 4);
        const double ratio = std::fabs(printed_mm - read_mm) / half_digit;
        worst_ratio = std::max(worst_ratio, ratio);
        // Half a printed digit, plus float precision (OpenSim rounded e.g. -885.7449951 mm, a float one ulp
        // below the tie -885.745, to -885.75).
        ASSERT_LE(std::fabs(printed_mm - read_mm), half_digit + 1e-4) << trc.marker_names()[m] << " row " << row << " axis " << k << ": "
                                     << printed_mm << " vs " << read_mm;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, 3 * (126 * 44 - 2809));
  RecordProperty("walking2_values_compared", compared);
  RecordProperty("walking2_worst_error_in_half_printed_digits", std::to_string(worst_ratio));

  // SOURCES.md: pelvis markers present in ~50% of frames, condyles/malleoli/joint centres in ~33%.
  const double rasi = c3d.NumValidFrames(c3d.RequireMarker("RASI")) / 1249.0;
  const double rlfc = c3d.NumValidFrames(c3d.RequireMarker("RLFC")) / 1249.0;
  EXPECT_GT(rasi, 0.4);
  EXPECT_LT(rasi, 0.6);
  EXPECT_GT(rlfc, 0.25);
  EXPECT_LT(rlfc, 0.4);
  // Overground walking: ~4 m of progression along the lab x axis.
  double min_x = 1e9, max_x = -1e9;
  const int sacrum = c3d.RequireMarker("RPSI");
  for (int f = 0; f < c3d.NumFrames(); ++f) {
    if (!c3d.IsValid(f, sacrum)) continue;
    min_x = std::min(min_x, c3d.Position(f, sacrum).x());
    max_x = std::max(max_x, c3d.Position(f, sacrum).x());
    EXPECT_GT(c3d.Position(f, sacrum).z(), 0.8);  // z up, metres
  }
  EXPECT_GT(max_x - min_x, 2.0);
}

const std::vector<std::string> kPigLowerBody = {"LASI", "RASI", "LPSI", "RPSI", "LTHI", "LKNE", "LTIB", "LANK",
                                                "LHEE", "LTOE", "RTHI", "RKNE", "RTIB", "RANK", "RHEE", "RTOE"};

TEST(C3dReal, ViconPlugInGaitFullBodyWalk) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const MarkerRecording r = ReadC3d(mocap / "vicon_pig_BELT_C/PiG_Motion-FlatFoot-Full.c3d");
  EXPECT_EQ(r.NumFrames(), 315);
  EXPECT_EQ(r.frame_rate(), 100.0);
  EXPECT_EQ(r.frame_numbers().front(), 148);
  EXPECT_EQ(r.frame_numbers().back(), 462);
  EXPECT_EQ(r.NumMarkers() + static_cast<int>(r.non_marker_points().size()), 193);
  EXPECT_EQ(r.metadata().at("subjects"), "BELT_C");
  // Plug-in Gait's measured widths (PROCESSING group, mm) as the subject's measurements in metres.
  for (const char* name : {"knee_width_r", "knee_width_l", "ankle_width_r", "ankle_width_l"}) {
    ASSERT_TRUE(r.subject_measurements().count(name)) << name;
    std::printf("%s %.1f mm\n", name, 1e3 * r.subject_measurements().at(name));
    const bool knee = std::string(name).rfind("knee", 0) == 0;
    EXPECT_GT(r.subject_measurements().at(name), knee ? 0.06 : 0.04) << name;
    EXPECT_LT(r.subject_measurements().at(name), knee ? 0.15 : 0.12) << name;
  }
  EXPECT_THAT(r.metadata().at("manufacturer"), HasSubstr("Vicon Nexus 1.4"));
  for (const char* name : {"LFHD", "RFHD", "LBHD", "RBHD", "C7", "T10", "CLAV", "STRN", "RBAK", "LSHO", "LELB",
                           "LWRA", "LWRB", "LFIN", "RSHO", "RELB", "RWRA", "RWRB", "RFIN", "PELO", "LFEO", "CentreOfMass"}) {
    EXPECT_TRUE(r.HasMarker(name)) << name;
  }
  for (const auto& name : kPigLowerBody) {
    EXPECT_EQ(r.NumValidFrames(r.RequireMarker(name)), 315) << name << " has gaps";
  }
  // Angles, forces, moments and powers are not markers.
  int angles = 0, forces = 0, moments = 0, powers = 0;
  for (const auto& p : r.non_marker_points()) {
    EXPECT_FALSE(r.HasMarker(p.name));
    angles += p.kind == PointKind::kAngle;
    forces += p.kind == PointKind::kForce;
    moments += p.kind == PointKind::kMoment;
    powers += p.kind == PointKind::kPower;
  }
  EXPECT_EQ(angles, 26);
  EXPECT_EQ(forces, 20);
  EXPECT_EQ(moments, 18);
  EXPECT_EQ(powers, 16);
  EXPECT_FALSE(r.HasMarker("RKneeAngles"));
  const NonMarkerPoint* knee = r.FindNonMarkerPoint("RKneeAngles");
  ASSERT_NE(knee, nullptr);
  EXPECT_EQ(knee->units, "deg");
  EXPECT_EQ(r.FindNonMarkerPoint("RKneeMoment")->units, "Nmm");
  EXPECT_EQ(r.FindNonMarkerPoint("RHipPower")->units, "W");
  double lo = 1e9, hi = -1e9;
  for (int f = 0; f < r.NumFrames(); ++f) {
    if (!knee->IsValid(f)) continue;
    lo = std::min(lo, knee->values[f].x());
    hi = std::max(hi, knee->values[f].x());
  }
  EXPECT_NEAR(lo, -3.8, 0.05);
  EXPECT_NEAR(hi, 54.3, 0.05);
  // Foot strikes and foot offs, on the recording's clock.
  ASSERT_EQ(r.events().size(), 12u);
  for (const auto& e : r.events()) {
    EXPECT_TRUE(e.label == "Foot Strike" || e.label == "Foot Off") << e.label;
    EXPECT_TRUE(e.context == "Left" || e.context == "Right") << e.context;
    EXPECT_GE(e.time, 0.0);
    EXPECT_LE(e.time, 3.15);
  }
}

TEST(C3dReal, ViconCalibrationAndLowerBodyTrials) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  struct Fact {
    const char* path;
    int frames;
    int points;
    int first_frame;
  };
  for (const Fact& fact : {Fact{"vicon_pig_BELT_C/PiG_Calibration-FlatFoot-Full.c3d", 94, 137, -1},
                           Fact{"vicon_pig_flatFoot/PiG_Motion3_FF.c3d", 293, 97, 725},
                           Fact{"vicon_pig_flatFoot/PiG_Calibration3_FF.c3d", 95, 66, -1}}) {
    SCOPED_TRACE(fact.path);
    const MarkerRecording r = ReadC3d(mocap / fact.path);
    EXPECT_EQ(r.NumFrames(), fact.frames);
    EXPECT_EQ(r.frame_rate(), 100.0);
    EXPECT_EQ(r.NumMarkers() + static_cast<int>(r.non_marker_points().size()), fact.points);
    if (fact.first_frame > 0) {
      EXPECT_EQ(r.frame_numbers().front(), fact.first_frame);
    }
    for (const auto& name : kPigLowerBody) EXPECT_TRUE(r.HasMarker(name)) << name;
  }
  const MarkerRecording ff = ReadC3d(mocap / "vicon_pig_flatFoot/PiG_Motion3_FF.c3d");
  EXPECT_TRUE(ff.HasMarker("*1"));  // unlabelled trajectories stay markers
  for (const char* angle : {"LHipAnglesV", "RKneeAnglesV", "RAnkleAnglesV", "LPelvisAnglesV", "RFootProgressAnglesV"}) {
    const NonMarkerPoint* p = ff.FindNonMarkerPoint(angle);
    ASSERT_NE(p, nullptr) << angle;
    EXPECT_EQ(p->kind, PointKind::kAngle);
    EXPECT_EQ(p->units, "deg");
  }
}

TEST(C3dReal, TruncatedCopyNamesTheFileAndByteOffset) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::string bytes = ReadBytes(mocap / "opensim_core_c3d_walking2/walking2.c3d");
  const fs::path dir = TempDir("truncated");
  const fs::path cut = dir / "walking2_cut.c3d";
  // Inside the data: 1249 frames of (44 x 4 + 96) floats from block 14.
  WriteBytes(cut, bytes.substr(0, bytes.size() - 5000));
  std::string error = ErrorOf([&] { ReadC3d(cut); });
  EXPECT_THAT(error, HasSubstr(cut.string() + " byte offset "));
  EXPECT_THAT(error, HasSubstr("truncated C3D file: 1249 frames of 1088 bytes from byte offset 6656 need 1365568 "
                               "bytes, but the file has 1360568 (1244 complete frames)"));
  // Inside the parameter section (12 blocks from byte 512).
  WriteBytes(cut, bytes.substr(0, 3000));
  EXPECT_THAT(ErrorOf([&] { ReadC3d(cut); }), HasSubstr("byte offset 514: truncated C3D file: the parameter section"));
  // Inside the header.
  WriteBytes(cut, bytes.substr(0, 100));
  EXPECT_THAT(ErrorOf([&] { ReadC3d(cut); }), HasSubstr(cut.string() + ": too short for a C3D file (100 bytes"));
}

TEST(C3dReal, WrongProcessorTypeByteIsAnError) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  std::string bytes = ReadBytes(mocap / "opensim_core_c3d_walking2/walking2.c3d");
  const fs::path dir = TempDir("processor");
  const fs::path patched = dir / "walking2_processor.c3d";
  ASSERT_EQ(bytes[512 + 3], 84);
  bytes[512 + 3] = 83;
  WriteBytes(patched, bytes);
  EXPECT_THAT(ErrorOf([&] { ReadC3d(patched); }),
              HasSubstr(patched.string() + " byte offset 515: unknown processor type byte 83 (expected 84 Intel, 85 "
                                           "DEC or 86 MIPS/SGI)"));
  // Read as MIPS (big-endian) the same bytes give nonsense that the checks catch.
  bytes[512 + 3] = 86;
  WriteBytes(patched, bytes);
  EXPECT_THAT(ErrorOf([&] { ReadC3d(patched); }), HasSubstr(patched.string()));
}

TEST(C3dReal, DamagedViconParametersGiveInputErrorsOrARecording) {
  LEGTRACK_REQUIRE_MOCAP_DIR(mocap);
  const std::string good = ReadBytes(mocap / "vicon_pig_flatFoot/PiG_Calibration3_FF.c3d");
  std::mt19937 rng(2024);
  std::uniform_int_distribution<size_t> where(0, std::min<size_t>(good.size() - 1, 512 * 18));
  std::uniform_int_distribution<int> value(0, 255);
  int rejected = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string bad = good;
    for (int k = 0; k < 1 + trial % 3; ++k) bad[where(rng)] = static_cast<char>(value(rng));
    try {
      ParseC3d(bad, "damaged.c3d");
    } catch (const InputError& e) {
      ++rejected;
      EXPECT_THAT(e.what(), HasSubstr("damaged.c3d"));
    }
  }
  EXPECT_GT(rejected, 0);
  // Every truncation of the real file inside its header, parameters or data is an error.
  for (size_t length : {size_t{0}, size_t{511}, size_t{512}, size_t{515}, size_t{2000}, size_t{9000}, good.size() / 2,
                        good.size() - 600}) {
    EXPECT_THAT(ErrorOf([&] { ParseC3d(good.substr(0, length), "cut.c3d"); }), HasSubstr("cut.c3d")) << length;
  }
}

}  // namespace
}  // namespace legtrack
