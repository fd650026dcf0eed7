#include "capture/session_io.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "core/cv_view.h"
#include "core/error.h"
#include "core/image_file.h"
#include "tests/test_images.h"
#include "tests/test_util.h"

namespace legtrack {
namespace {

using ::legtrack::test::TempDir;
using ::legtrack::test::TexturedFrame;
using ::legtrack::test::ErrorOf;

using ::testing::HasSubstr;
namespace fs = std::filesystem;

cv::Mat AsMat(const ImageU8& image) { return CvView(image); }

// Writes `count` frames with cv::VideoWriter (ffmpeg backend); false if this OpenCV cannot encode it.
bool WriteVideo(const fs::path& path, const char* fourcc, int width, int height, int count) {
  cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]),
                         60.0, cv::Size(width, height), true);
  if (!writer.isOpened()) return false;
  for (int i = 0; i < count; ++i) writer.write(AsMat(TexturedFrame(width, height, i)));
  writer.release();
  return true;
}

double MeanAbsDifference(const ImageU8& a, const ImageU8& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.data.size(); ++i) sum += std::abs(int(a.data[i]) - int(b.data[i]));
  return sum / a.data.size();
}

TEST(SessionIo, VideoErrorsNameThePath) {
  const fs::path dir = TempDir("errors");
  EXPECT_THAT(ErrorOf([&] { VideoReader reader(dir / "absent.mkv"); }), HasSubstr("absent.mkv: no such video file"));
}

TEST(SessionIo, Ffv1VideoReadsBackFrameExactlyInOrder) {
  const fs::path dir = TempDir("ffv1");
  const fs::path path = dir / "cam1.mkv";
  ASSERT_TRUE(WriteVideo(path, "FFV1", 96, 64, 7)) << "this OpenCV cannot write FFV1 .mkv";
  EXPECT_EQ(VideoReader::CountFrames(path), 7);
  VideoReader reader(path, ColorMode::kBgr);
  EXPECT_NEAR(reader.FrameRate(), 60.0, 1e-6);
  ImageU8 frame;
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(reader.Read(&frame)) << "frame " << i;
    EXPECT_EQ(frame, TexturedFrame(96, 64, i)) << "frame " << i << " is not byte-identical";
  }
  EXPECT_FALSE(reader.Read(&frame));
  // Seeking backwards reopens and decodes forward.
  ASSERT_TRUE(reader.SeekTo(4));
  ASSERT_TRUE(reader.Read(&frame));
  EXPECT_EQ(frame, TexturedFrame(96, 64, 4));
  EXPECT_FALSE(reader.SeekTo(9));
  // Gray: the decoded colours through core/image_file.h ConvertColor (OpenCV's weights).
  VideoReader gray_reader(path, ColorMode::kGray);
  ASSERT_TRUE(gray_reader.SeekTo(2));
  ASSERT_TRUE(gray_reader.Read(&frame));
  EXPECT_EQ(frame, ConvertColor(TexturedFrame(96, 64, 2), ColorMode::kGray));
}

TEST(SessionIo, MjpgVideoReadsBackWithinJpegTolerance) {
  const fs::path dir = TempDir("mjpg");
  const fs::path path = dir / "cam1.avi";
  ASSERT_TRUE(WriteVideo(path, "MJPG", 96, 64, 5)) << "this OpenCV cannot write MJPG .avi";
  EXPECT_EQ(VideoReader::CountFrames(path), 5);
  VideoReader reader(path);
  ImageU8 frame;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(reader.Read(&frame));
    ASSERT_TRUE(frame.SameShape(TexturedFrame(96, 64, i)));
    // Each frame is nearest to its own original (decode order), and close to it in absolute terms.
    const double own = MeanAbsDifference(frame, TexturedFrame(96, 64, i));
    EXPECT_LT(own, 12.0) << "frame " << i;
    EXPECT_LT(own, MeanAbsDifference(frame, TexturedFrame(96, 64, (i + 1) % 5))) << "frame " << i;
  }
}

TEST(SessionIo, LoaderServesImagesAndVideoFramesOfOneSession) {
  const fs::path dir = TempDir("loader");
  SessionConfig config;
  config.frame_pattern = "{frame:04d}.png";
  config.first_frame = 1;
  config.cameras = {{"cam1", 0.0, {3}, "", ""}, {"cam2", 0.0, {}, "", ""}};
  WriteSessionConfig(dir / "session.yaml", config);
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  for (int frame : {1, 2, 4, 5}) WriteImage(dir / "cam1" / pattern.Format(frame), TexturedFrame(96, 64, 10 + frame));
  ASSERT_TRUE(WriteVideo(dir / "cam2.mkv", "FFV1", 96, 64, 5));

  const ImageSession session = OpenImageSession(dir);
  EXPECT_TRUE(session.summary().IsComplete()) << session.summary().FullReport();
  EXPECT_EQ(session.camera("cam2").source, FrameSourceKind::kVideo);
  EXPECT_EQ(session.summary().ticks_all_cameras, 4);

  Rig rig;
  for (const char* name : {"cam1", "cam2"}) {
    Camera camera;
    camera.name = name;
    camera.width = 96;
    camera.height = 64;
    rig.cameras.push_back(camera);
  }
  SessionFrameLoader loader(session, ColorMode::kAsStored, &rig);
  EXPECT_EQ(loader.Load("cam1", 4), TexturedFrame(96, 64, 14));
  // Video frame n is the (n - first_frame)-th decoded frame, in any order of requests.
  EXPECT_EQ(loader.Load("cam2", 5), TexturedFrame(96, 64, 4));
  EXPECT_EQ(loader.Load("cam2", 2), TexturedFrame(96, 64, 1));
  EXPECT_EQ(loader.Load("cam2", 3), TexturedFrame(96, 64, 2));
  EXPECT_THAT(ErrorOf([&] { loader.Load("cam1", 3); }),
              HasSubstr("camera 'cam1' frame 3 does not exist: it is listed as dropped in session.yaml"));
  EXPECT_THAT(ErrorOf([&] { loader.Load("cam3", 1); }), HasSubstr("the session has no camera 'cam3'"));

  rig.cameras[0].width = 640;
  SessionFrameLoader checked(session, ColorMode::kAsStored, &rig);
  EXPECT_THAT(ErrorOf([&] { checked.Load("cam1", 1); }),
              HasSubstr("image is 96x64 but the rig's camera 'cam1' has image_size [640, 64]"));
}

TEST(SessionIo, LoadIntoReusesTheCallersImageAndGivesLoadsPixels) {
  const fs::path dir = TempDir("load_into");
  SessionConfig config;
  config.frame_pattern = "{frame:04d}.png";
  config.first_frame = 1;
  config.cameras = {{"cam1", 0.0, {}, "", ""}, {"cam2", 0.0, {}, "", ""}};
  WriteSessionConfig(dir / "session.yaml", config);
  const FramePattern pattern = FramePattern::Parse(config.frame_pattern);
  for (int frame = 1; frame <= 3; ++frame) {
    WriteImage(dir / "cam1" / pattern.Format(frame), TexturedFrame(96, 64, 10 + frame));
  }
  ASSERT_TRUE(WriteVideo(dir / "cam2.mkv", "FFV1", 96, 64, 3));
  const ImageSession session = OpenImageSession(dir);

  // Image files decode straight into the buffer, video frames are copied into it; in gray both
  // convert (the PNG through the codec, the video frame through ConvertColor).
  for (const ColorMode mode : {ColorMode::kAsStored, ColorMode::kGray, ColorMode::kBgr}) {
    for (const char* camera : {"cam1", "cam2"}) {
      SCOPED_TRACE(std::string(camera) + " " + ColorModeToString(mode));
      SessionFrameLoader loader(session, mode);
      SessionFrameLoader reference(session, mode);
      ImageU8 image;
      loader.LoadInto(camera, 1, &image);
      EXPECT_EQ(image, reference.Load(camera, 1));
      const std::uint8_t* const buffer = image.data.data();
      for (int frame : {2, 3}) {
        loader.LoadInto(camera, frame, &image);
        EXPECT_EQ(image.data.data(), buffer) << "frame " << frame << " reallocated the image";
        EXPECT_EQ(image, reference.Load(camera, frame)) << "frame " << frame;
      }
    }
  }
  // An image of another shape is reshaped to the frame's.
  SessionFrameLoader loader(session, ColorMode::kGray);
  ImageU8 image(7, 5, 3);
  loader.LoadInto("cam1", 2, &image);
  EXPECT_EQ(image, ReadImageU8(dir / "cam1" / pattern.Format(2), ColorMode::kGray));
}

}  // namespace
}  // namespace legtrack
