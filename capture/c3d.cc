#include "capture/c3d.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <vector>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/log.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr EnumName<C3dProcessor> kC3dProcessorNames[] = {
    {C3dProcessor::kIntel, "intel"},
    {C3dProcessor::kDec, "dec"},
    {C3dProcessor::kMips, "mips"},
};

constexpr size_t kBlockBytes = 512;
constexpr uint8_t kHeaderKey = 0x50;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Upper(std::string text) {
  for (char& c : text) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return text;
}

std::string TrimLabel(std::string_view s) {
  auto is_pad = [](char c) { return c == ' ' || c == '\0' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && is_pad(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_pad(s.back())) s.remove_suffix(1);
  return std::string(s);
}

// Reads numbers from the file bytes in the file's byte order. The checked readers throw InputError naming
// the source and the byte offset when the read would leave the data; the Unchecked ones are for the data
// section, whose extent is checked once before the loop.
class ByteReader {
 public:
  ByteReader(std::string_view bytes, std::string source) : bytes_(bytes), source_(std::move(source)) {}

  void set_processor(C3dProcessor processor) { processor_ = processor; }
  C3dProcessor processor() const { return processor_; }
  size_t size() const { return bytes_.size(); }
  const std::string& source() const { return source_; }

  [[noreturn]] void Fail(size_t offset, const std::string& problem, const std::string& hint = "") const {
    ThrowInputError(source_ + " byte offset " + std::to_string(offset), problem, hint);
  }

  // Throws unless [offset, offset + count) lies inside [0, limit) (limit defaults to the file size).
  void Require(size_t offset, size_t count, const char* what, size_t limit = SIZE_MAX) const {
    const size_t end_limit = std::min(limit, bytes_.size());
    if (offset > end_limit || count > end_limit - offset) {
      Fail(offset, std::string("truncated or corrupt C3D file: reading ") + std::to_string(count) + " bytes of " +
                       what + " runs past " +
                       (limit < bytes_.size() ? "the end of the parameter section at byte " + std::to_string(limit)
                                              : "the end of the file (" + std::to_string(bytes_.size()) + " bytes)"),
           "The file is probably cut short; copy it again from its source");
    }
  }

  uint8_t U8(size_t offset, const char* what, size_t limit = SIZE_MAX) const {
    Require(offset, 1, what, limit);
    return static_cast<uint8_t>(bytes_[offset]);
  }
  int8_t I8(size_t offset, const char* what, size_t limit = SIZE_MAX) const {
    return static_cast<int8_t>(U8(offset, what, limit));
  }
  uint16_t U16(size_t offset, const char* what, size_t limit = SIZE_MAX) const {
    Require(offset, 2, what, limit);
    return U16Unchecked(offset);
  }
  int16_t I16(size_t offset, const char* what, size_t limit = SIZE_MAX) const {
    return static_cast<int16_t>(U16(offset, what, limit));
  }
  double F32(size_t offset, const char* what, size_t limit = SIZE_MAX) const {
    Require(offset, 4, what, limit);
    return F32Unchecked(offset);
  }
  std::string_view Bytes(size_t offset, size_t count, const char* what, size_t limit = SIZE_MAX) const {
    Require(offset, count, what, limit);
    return bytes_.substr(offset, count);
  }

  uint16_t U16Unchecked(size_t offset) const {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes_.data()) + offset;
    if (processor_ == C3dProcessor::kMips) return static_cast<uint16_t>((p[0] << 8) | p[1]);
    return static_cast<uint16_t>(p[0] | (p[1] << 8));
  }
  int16_t I16Unchecked(size_t offset) const { return static_cast<int16_t>(U16Unchecked(offset)); }

  double F32Unchecked(size_t offset) const {
    const auto* p = reinterpret_cast<const unsigned char*>(bytes_.data()) + offset;
    switch (processor_) {
      case C3dProcessor::kIntel: {
        const uint32_t bits = static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
                              (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
        return BitsToFloat(bits);
      }
      case C3dProcessor::kMips: {
        const uint32_t bits = (static_cast<uint32_t>(p[0]) << 24) | (static_cast<uint32_t>(p[1]) << 16) |
                              (static_cast<uint32_t>(p[2]) << 8) | static_cast<uint32_t>(p[3]);
        return BitsToFloat(bits);
      }
      case C3dProcessor::kDec: {
        // VAX F-float: two little-endian 16-bit words; the first holds sign (bit 15), an excess-128
        // exponent (bits 14..7) and the top 7 fraction bits, the second the low 16 fraction bits. The value
        // is 0.1f x 2^(e - 128) with a hidden leading 1 after the binary point: the word swap of IEEE's
        // layout and an exponent two lower (the "divide by 4"), done here arithmetically so that VAX's
        // largest exponents do not overflow IEEE's.
        const uint32_t word0 = static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8);
        const uint32_t word1 = static_cast<uint32_t>(p[2]) | (static_cast<uint32_t>(p[3]) << 8);
        const bool negative = (word0 & 0x8000u) != 0;
        const int exponent = static_cast<int>((word0 >> 7) & 0xffu);
        if (exponent == 0) return negative ? kNaN : 0.0;  // sign set + zero exponent: VAX reserved operand
        const uint32_t fraction = ((word0 & 0x7fu) << 16) | word1;
        const double magnitude = std::ldexp(static_cast<double>(0x800000u | fraction), exponent - 128 - 24);
        return negative ? -magnitude : magnitude;
      }
    }
    return kNaN;
  }

 private:
  static double BitsToFloat(uint32_t bits) {
    float f;
    std::memcpy(&f, &bits, sizeof(f));
    return f;
  }

  std::string_view bytes_;
  std::string source_;
  C3dProcessor processor_ = C3dProcessor::kIntel;
};

struct Parameter {
  int group_id = 0;
  std::string group;  // upper case, resolved after the whole section is read
  std::string name;   // upper case
  int type = 0;       // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  size_t data_offset = 0;
  size_t count = 0;  // number of elements (product of dims; 1 for a scalar)
};

class ParameterSection {
 public:
  ParameterSection(const ByteReader& reader, size_t begin, size_t end) : reader_(reader) { Parse(begin, end); }

  const Parameter* Find(const std::string& group, const std::string& name) const {
    for (const auto& p : parameters_) {
      if (p.group == group && p.name == name) return &p;
    }
    return nullptr;
  }

  // Integer values (int16 as signed, bytes as unsigned, floats rounded).
  std::vector<int> Ints(const Parameter& p) const {
    std::vector<int> out;
    out.reserve(p.count);
    for (size_t i = 0; i < p.count; ++i) {
      if (p.type == 2) out.push_back(reader_.I16Unchecked(p.data_offset + 2 * i));
      else if (p.type == 1) out.push_back(static_cast<uint8_t>(RawByte(p.data_offset + i)));
      else if (p.type == 4) {
        const double v = reader_.F32Unchecked(p.data_offset + 4 * i);
        out.push_back(std::isfinite(v) && std::fabs(v) < 2e9 ? static_cast<int>(std::lround(v)) : 0);
      }
    }
    return out;
  }
  // Integer values with int16 read unsigned (counts and block numbers above 32767).
  std::vector<long> UnsignedInts(const Parameter& p) const {
    std::vector<long> out;
    if (p.type != 2) {
      for (int v : Ints(p)) out.push_back(v);
      return out;
    }
    out.reserve(p.count);
    for (size_t i = 0; i < p.count; ++i) out.push_back(reader_.U16Unchecked(p.data_offset + 2 * i));
    return out;
  }
  std::vector<double> Floats(const Parameter& p) const {
    std::vector<double> out;
    if (p.type != 4) {
      for (int v : Ints(p)) out.push_back(v);
      return out;
    }
    out.reserve(p.count);
    for (size_t i = 0; i < p.count; ++i) out.push_back(reader_.F32Unchecked(p.data_offset + 4 * i));
    return out;
  }
  // Character data as strings: dims[0] is the length of each, the other dimensions count them; a parameter
  // with 0 or 1 dimension is one string. Padding (spaces, NULs) is trimmed.
  std::vector<std::string> Strings(const Parameter& p) const {
    std::vector<std::string> out;
    if (p.type != -1) return out;
    if (p.dims.size() <= 1) {
      out.push_back(TrimLabel(Raw(p.data_offset, p.count)));
      return out;
    }
    const size_t length = static_cast<size_t>(p.dims[0]);
    if (length == 0) return out;
    const size_t n = p.count / length;
    out.reserve(n);
    for (size_t i = 0; i < n; ++i) out.push_back(TrimLabel(Raw(p.data_offset + i * length, length)));
    return out;
  }

  std::optional<long> FirstUnsigned(const std::string& group, const std::string& name) const {
    const Parameter* p = Find(group, name);
    if (p == nullptr || p->count == 0 || p->type == -1) return std::nullopt;
    return UnsignedInts(*p)[0];
  }
  std::optional<double> FirstFloat(const std::string& group, const std::string& name) const {
    const Parameter* p = Find(group, name);
    if (p == nullptr || p->count == 0 || p->type == -1) return std::nullopt;
    return Floats(*p)[0];
  }
  std::string String(const std::string& group, const std::string& name) const {
    const Parameter* p = Find(group, name);
    if (p == nullptr) return "";
    const auto s = Strings(*p);
    std::string joined;
    for (const auto& x : s) {
      if (x.empty()) continue;
      joined += (joined.empty() ? "" : ",") + x;
    }
    return joined;
  }
  std::vector<std::string> StringList(const std::string& group, const std::string& name) const {
    const Parameter* p = Find(group, name);
    return p == nullptr ? std::vector<std::string>{} : Strings(*p);
  }

 private:
  char RawByte(size_t offset) const { return reader_.Bytes(offset, 1, "parameter data")[0]; }
  std::string_view Raw(size_t offset, size_t count) const { return reader_.Bytes(offset, count, "parameter data"); }

  void Parse(size_t begin, size_t end) {
    std::map<int, std::string> group_names;
    size_t p = begin;
    while (p + 2 <= end) {
      const int name_length = std::abs(static_cast<int>(reader_.I8(p, "a parameter name length", end)));
      if (name_length == 0) break;  // end of the parameter list
      const int id = reader_.I8(p + 1, "a parameter group id", end);
      const std::string name = Upper(std::string(reader_.Bytes(p + 2, name_length, "a parameter name", end)));
      const size_t q = p + 2 + name_length;
      const int offset = reader_.I16(q, "a parameter's offset to the next", end);
      if (id < 0) {
        group_names[-id] = name;
      } else if (id > 0) {
        Parameter parameter;
        parameter.group_id = id;
        parameter.name = name;
        parameter.type = reader_.I8(q + 2, "a parameter type", end);
        if (parameter.type != -1 && parameter.type != 1 && parameter.type != 2 && parameter.type != 4) {
          reader_.Fail(q + 2, "parameter '" + name + "' has type " + std::to_string(parameter.type) +
                                  " (expected -1 char, 1 byte, 2 integer or 4 float)",
                       "The parameter section is corrupt");
        }
        const int num_dims = reader_.U8(q + 3, "a parameter's number of dimensions", end);
        if (num_dims > 7) {
          reader_.Fail(q + 3, "parameter '" + name + "' has " + std::to_string(num_dims) +
                                  " dimensions (at most 7 allowed)",
                       "The parameter section is corrupt");
        }
        size_t count = 1;
        for (int d = 0; d < num_dims; ++d) {
          const int dim = reader_.U8(q + 4 + d, "a parameter dimension", end);
          parameter.dims.push_back(dim);
          count *= static_cast<size_t>(dim);  // at most 255^7, no overflow in 64 bits
        }
        parameter.count = count;
        parameter.data_offset = q + 4 + num_dims;
        const size_t element_bytes = static_cast<size_t>(std::abs(parameter.type));
        reader_.Require(parameter.data_offset, count * element_bytes,
                        ("the data of parameter '" + name + "'").c_str(), end);
        parameters_.push_back(std::move(parameter));
      }
      if (offset == 0) break;  // last entry
      if (offset < 0) {
        reader_.Fail(q, "parameter '" + name + "' points backwards to the next entry (offset " +
                            std::to_string(offset) + ")",
                     "The parameter section is corrupt");
      }
      p = q + static_cast<size_t>(offset);
    }
    for (auto& parameter : parameters_) {
      const auto it = group_names.find(parameter.group_id);
      if (it != group_names.end()) parameter.group = it->second;
    }
  }

  const ByteReader& reader_;
  std::vector<Parameter> parameters_;
};

struct TypeList {
  std::string list;        // POINT parameter naming the points, e.g. ANGLES
  std::string units_name;  // POINT parameter prefix of the units, e.g. ANGLE (-> ANGLE_UNITS)
  PointKind kind;
};

}  // namespace

std::string C3dProcessorToString(C3dProcessor processor) { return EnumToName(kC3dProcessorNames, processor); }

C3dProcessor StringToC3dProcessor(const std::string& text, const std::string& where) {
  return EnumFromName(kC3dProcessorNames, text, where, "C3D processor type");
}

MarkerRecording ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options) {
  const std::string bytes = ReadFileToString(path);
  return ParseC3d(bytes, path, options);
}

namespace {

// Where the parameter section lies (checked against the header and the file size); sets the
// reader's byte order from its processor byte.
struct ParameterBounds {
  size_t start = 0, end = 0;
};
ParameterBounds LocateParameters(ByteReader& reader, std::string_view bytes) {
  // Header bytes 1-2 do not depend on the byte order.
  const uint8_t parameter_block = reader.U8(0, "the parameter block pointer");
  const uint8_t key = reader.U8(1, "the header key");
  if (key != kHeaderKey) {
    reader.Fail(1, "not a C3D file: header byte 2 is " + std::to_string(key) + " (expected 80, 0x50)");
  }
  if (parameter_block < 2) {
    reader.Fail(0, "the parameter section pointer is block " + std::to_string(parameter_block) +
                       " (the first block is the header, so it must be 2 or more)",
                "The header is corrupt");
  }
  const size_t parameter_start = (static_cast<size_t>(parameter_block) - 1) * kBlockBytes;
  reader.Require(parameter_start, 4, "the parameter section header");
  const uint8_t processor_byte = reader.U8(parameter_start + 3, "the processor type");
  if (processor_byte < 84 || processor_byte > 86) {
    reader.Fail(parameter_start + 3,
                "unknown processor type byte " + std::to_string(processor_byte) +
                    " (expected 84 Intel, 85 DEC or 86 MIPS/SGI)",
                "The byte order of the file cannot be known; the file is corrupt or not a C3D file");
  }
  reader.set_processor(static_cast<C3dProcessor>(processor_byte));
  const uint8_t parameter_blocks = reader.U8(parameter_start + 2, "the parameter block count");
  size_t parameter_end = bytes.size();
  if (parameter_blocks > 0) {
    parameter_end = parameter_start + parameter_blocks * kBlockBytes;
    if (parameter_end > bytes.size()) {
      reader.Fail(parameter_start + 2,
                  "truncated C3D file: the parameter section has " + std::to_string(parameter_blocks) +
                      " blocks (to byte " + std::to_string(parameter_end) + ") but the file has " +
                      std::to_string(bytes.size()) + " bytes",
                  "The file is probably cut short; copy it again from its source");
    }
  }
  return {parameter_start + 4, parameter_end};
}

// The header words the reader uses (1-based word n at byte 2 (n - 1)).
struct C3dHeader {
  long points = 0, analog_words = 0, first_frame = 0, last_frame = 0, data_start = 0, analog_samples = 0;
  double scale = 0.0, rate = 0.0;
};
C3dHeader ReadHeader(const ByteReader& reader) {
  C3dHeader h;
  h.points = reader.U16(2, "the header point count");
  h.analog_words = reader.U16(4, "the header analog word count");
  h.first_frame = reader.U16(6, "the header first frame");
  h.last_frame = reader.U16(8, "the header last frame");
  h.scale = reader.F32(12, "the header scale factor");
  h.data_start = reader.U16(16, "the header data start block");
  h.analog_samples = reader.U16(18, "the header analog samples per frame");
  h.rate = reader.F32(20, "the header frame rate");
  return h;
}

// How the data section is laid out: points, storage, rate, frames and the analog words between them.
struct DataLayout {
  long num_points = 0;
  double scale = 0.0;
  bool is_float = false;
  double rate = 0.0;
  size_t data_offset = 0;
  long first_frame = 0, num_frames = 0;
  std::optional<long> analog_used;
  std::optional<double> analog_rate;
  long analog_words = 0;
  size_t word_bytes = 0, point_bytes = 0, frame_bytes = 0;
};

// POINT:USED, SCALE, RATE and DATA_START (the header's where absent), each checked.
void ReadPointFormat(const std::string& name, const ParameterSection& parameters, const C3dHeader& header,
                     DataLayout* layout) {
  layout->num_points = parameters.FirstUnsigned("POINT", "USED").value_or(header.points);
  if (layout->num_points != header.points) {
    ThrowInputError(name, "POINT:USED is " + std::to_string(layout->num_points) + " but the header says " +
                              CountOf(header.points, "point") + " per frame",
                    "The file is inconsistent; re-export it");
  }
  const double scale = parameters.FirstFloat("POINT", "SCALE").value_or(header.scale);
  layout->scale = scale;
  layout->is_float = scale < 0;
  if (!std::isfinite(scale) || scale == 0) {
    ThrowInputError(name, "POINT:SCALE is " + FormatDouble(scale) + "; integer data cannot be scaled",
                    "The file is corrupt");
  }
  const double rate = parameters.FirstFloat("POINT", "RATE").value_or(header.rate);
  layout->rate = rate;
  if (!std::isfinite(rate) || !(rate > 0)) {
    ThrowInputError(name, "the frame rate (POINT:RATE / header) is " + FormatDouble(rate) + " Hz",
                    "The frame rate must be positive");
  }
  const long data_start = parameters.FirstUnsigned("POINT", "DATA_START").value_or(header.data_start);
  if (data_start < 2) {
    ThrowInputError(name, "the data section starts at block " + std::to_string(data_start) +
                              " (POINT:DATA_START / header word 9; must be 2 or more)",
                    "The file is corrupt");
  }
  layout->data_offset = (static_cast<size_t>(data_start) - 1) * kBlockBytes;
}

// Frame count and first frame number: TRIAL:ACTUAL_START/END_FIELD, else POINT:LONG_FRAMES or
// POINT:FRAMES for the count, else the header's.
void ReadFrameRange(const ParameterSection& parameters, const C3dHeader& header, DataLayout* layout) {
  long first_frame = header.first_frame;
  long num_frames = header.last_frame >= header.first_frame ? header.last_frame - header.first_frame + 1 : 0;
  const Parameter* start_field = parameters.Find("TRIAL", "ACTUAL_START_FIELD");
  const Parameter* end_field = parameters.Find("TRIAL", "ACTUAL_END_FIELD");
  const std::optional<double> long_frames = parameters.FirstFloat("POINT", "LONG_FRAMES");
  const std::optional<long> point_frames = parameters.FirstUnsigned("POINT", "FRAMES");
  if (start_field != nullptr && end_field != nullptr && start_field->type == 2 && end_field->type == 2 &&
      start_field->count >= 2 && end_field->count >= 2) {
    const auto s = parameters.UnsignedInts(*start_field);
    const auto e = parameters.UnsignedInts(*end_field);
    const long start = s[0] + 65536L * s[1];
    const long end = e[0] + 65536L * e[1];
    if (end >= start) {
      first_frame = start;
      num_frames = end - start + 1;
    }
  } else if (long_frames && std::isfinite(*long_frames) && *long_frames >= 0 && *long_frames < 2e9) {
    num_frames = static_cast<long>(std::lround(*long_frames));
  } else if (point_frames) {
    num_frames = *point_frames;
  }
  layout->first_frame = first_frame;
  layout->num_frames = num_frames;
}

// Analog words per frame (skipped), checked against the header.
void ReadAnalogWords(const std::string& name, const ParameterSection& parameters, const C3dHeader& header,
                     DataLayout* layout) {
  layout->analog_used = parameters.FirstUnsigned("ANALOG", "USED");
  layout->analog_rate = parameters.FirstFloat("ANALOG", "RATE");
  const std::optional<long>& analog_used = layout->analog_used;
  const std::optional<double>& analog_rate = layout->analog_rate;
  long analog_samples = header.analog_samples;
  if (analog_samples == 0 && analog_rate && std::isfinite(*analog_rate) && *analog_rate > 0) {
    const double ratio = *analog_rate / layout->rate;
    if (!(ratio < 65536)) {
      ThrowInputError(name, "ANALOG:RATE " + FormatDouble(*analog_rate) + " Hz over the frame rate " +
                                FormatDouble(layout->rate) + " Hz is not a number of samples per frame",
                      "The file is corrupt");
    }
    analog_samples = std::lround(ratio);
  }
  layout->analog_words = header.analog_words;
  if (analog_used) {
    layout->analog_words = *analog_used * analog_samples;
    if (layout->analog_words != header.analog_words) {
      ThrowInputError(name, "ANALOG:USED " + std::to_string(*analog_used) + " x " + CountOf(analog_samples, "sample") +
                                " per frame = " + CountOf(layout->analog_words, "analog word") +
                                " per frame, but the header says " +
                                std::to_string(header.analog_words),
                      "The file is inconsistent; re-export it");
    }
  }
}

// A plausible frame count, and a data section that holds every frame; sets the frame's byte sizes.
void CheckDataSection(const ByteReader& reader, std::string_view bytes, DataLayout* layout) {
  const std::string& name = reader.source();
  const long num_frames = layout->num_frames;
  // A recording holds at most 2^28 frames (over 12 days at 250 Hz); more means a corrupt frame count.
  constexpr long kMaxFrames = 1L << 28;
  if (num_frames > kMaxFrames) {
    ThrowInputError(name, "the file claims " + std::to_string(num_frames) + " frames (first " +
                              std::to_string(layout->first_frame) + ")",
                    "The frame numbers in the header or TRIAL parameters are corrupt");
  }
  layout->word_bytes = layout->is_float ? 4 : 2;
  layout->point_bytes = 4 * layout->word_bytes;
  const size_t frame_bytes =
      (4 * static_cast<size_t>(layout->num_points) + static_cast<size_t>(layout->analog_words)) * layout->word_bytes;
  layout->frame_bytes = frame_bytes;
  const size_t data_offset = layout->data_offset;
  if (num_frames > 0 && frame_bytes > 0) {
    const size_t available = data_offset <= bytes.size() ? bytes.size() - data_offset : 0;
    const size_t complete = available / frame_bytes;
    if (static_cast<size_t>(num_frames) > complete) {
      reader.Fail(data_offset + complete * frame_bytes,
                  "truncated C3D file: " + CountOf(num_frames, "frame") + " of " + std::to_string(frame_bytes) +
                      " bytes from byte offset " + std::to_string(data_offset) + " need " +
                      std::to_string(data_offset + num_frames * frame_bytes) + " bytes, but the file has " +
                      std::to_string(bytes.size()) + " (" + CountOf(complete, "complete frame") +
                      ")",
                  "The file is probably cut short; copy it again from its source");
    }
  }
}

// The points' length unit and up axis (POINT:UNITS, POINT:Y_SCREEN or the option) and what they make
// of a file point in the world.
struct PointAxes {
  std::string units_text;
  LengthUnit units = LengthUnit::kMillimetre;
  UpAxis up = UpAxis::kZ;
  Eigen::Matrix3d world_from_file;
  double metres_per_unit = 1.0;
};
PointAxes ReadUnitsAndAxes(const std::string& name, const ParameterSection& parameters, const C3dReadOptions& options) {
  PointAxes axes;
  axes.units_text = parameters.String("POINT", "UNITS");
  if (axes.units_text.empty()) {
    LogWarning(name + ": POINT:UNITS is empty or absent; reading the points as mm");
  } else {
    axes.units = StringToLengthUnit(axes.units_text, name + " (POINT:UNITS)");
  }
  UpAxis up = options.up_axis;
  if (up == UpAxis::kAuto) {
    const std::string y_screen = Upper(parameters.String("POINT", "Y_SCREEN"));
    const char axis = y_screen.empty() ? 'Z' : y_screen.back();
    if (axis == 'Y') {
      up = UpAxis::kY;
    } else {
      up = UpAxis::kZ;
      if (!y_screen.empty() && axis != 'Z') {
        LogWarning(name + ": POINT:Y_SCREEN '" + y_screen + "' names no Y or Z up axis; reading as Z up");
      }
    }
  }
  axes.up = up;
  axes.world_from_file = WorldFromFileAxes(up);
  axes.metres_per_unit = MetresPerUnit(axes.units);
  return axes;
}

// Labels: LABELS, LABELS2, LABELS3, ...; a point without one is named POINT<n> (1-based).
std::vector<std::string> ReadPointLabels(const std::string& name, const ParameterSection& parameters, long num_points) {
  std::vector<std::string> labels = parameters.StringList("POINT", "LABELS");
  for (int k = 2; static_cast<long>(labels.size()) < num_points; ++k) {
    const Parameter* more = parameters.Find("POINT", "LABELS" + std::to_string(k));
    if (more == nullptr) break;
    for (auto& label : parameters.Strings(*more)) labels.push_back(std::move(label));
  }
  labels.resize(std::max<size_t>(labels.size(), static_cast<size_t>(num_points)));
  int unnamed = 0;
  for (long i = 0; i < num_points; ++i) {
    if (labels[i].empty()) {
      labels[i] = "POINT" + std::to_string(i + 1);
      ++unnamed;
    }
  }
  if (unnamed > 0) {
    LogWarning(name + ": " + CountOf(unnamed, "point has", "points have") + " no label; named POINT<n> (1-based)");
  }
  return labels;
}

// Which points are not markers: label -> kind, units (the POINT type lists, those of TYPE_GROUPS too).
std::map<std::string, std::pair<PointKind, std::string>> NonMarkerLabels(const ParameterSection& parameters) {
  std::vector<TypeList> type_lists = {
      {"ANGLES", "ANGLE", PointKind::kAngle},       {"FORCES", "FORCE", PointKind::kForce},
      {"MOMENTS", "MOMENT", PointKind::kMoment},    {"POWERS", "POWER", PointKind::kPower},
      {"SCALARS", "SCALAR", PointKind::kScalar},    {"REACTIONS", "REACTION", PointKind::kReaction},
      {"MODELED", "MODELED", PointKind::kModeled}, {"MODELLED", "MODELLED", PointKind::kModeled}};
  const auto pairs = parameters.StringList("POINT", "TYPE_GROUPS");
  for (size_t i = 0; i + 1 < pairs.size(); i += 2) {
    const std::string list = Upper(pairs[i]);
    const bool known = std::any_of(type_lists.begin(), type_lists.end(),
                                   [&](const TypeList& t) { return t.list == list; });
    if (!known && !list.empty()) type_lists.push_back({list, Upper(pairs[i + 1]), PointKind::kScalar});
  }
  std::map<std::string, std::pair<PointKind, std::string>> non_marker;  // label -> kind, units
  for (const auto& t : type_lists) {
    const std::string list_units = t.kind == PointKind::kModeled ? std::string("m")
                                                                 : parameters.String("POINT", t.units_name + "_UNITS");
    for (const auto& label : parameters.StringList("POINT", t.list)) {
      if (!label.empty()) non_marker.emplace(label, std::make_pair(t.kind, list_units));
    }
  }
  return non_marker;
}

// Every point assigned to a marker or a non-marker slot (-1: not read).
struct PointSlots {
  std::vector<std::string> marker_names;
  std::vector<int> marker_slot, other_slot;
  std::vector<NonMarkerPoint> others;
};
PointSlots AssignPoints(const ParameterSection& parameters, const std::vector<std::string>& labels,
                        const DataLayout& layout, bool keep_non_marker_points) {
  const auto non_marker = NonMarkerLabels(parameters);
  PointSlots slots;
  slots.marker_slot.assign(layout.num_points, -1);
  slots.other_slot.assign(layout.num_points, -1);
  for (long i = 0; i < layout.num_points; ++i) {
    const auto it = non_marker.find(labels[i]);
    if (it == non_marker.end()) {
      slots.marker_slot[i] = static_cast<int>(slots.marker_names.size());
      slots.marker_names.push_back(labels[i]);
    } else if (keep_non_marker_points) {
      slots.other_slot[i] = static_cast<int>(slots.others.size());
      NonMarkerPoint point;
      point.name = labels[i];
      point.kind = it->second.first;
      point.units = it->second.second;
      point.values.assign(layout.num_frames, Eigen::Vector3d::Constant(kNaN));
      slots.others.push_back(std::move(point));
    }
  }
  return slots;
}

// The point samples of every frame into the recording (markers in the world, metres) and the kept
// non-marker points; a sample marked valid with a non-finite coordinate is a gap, with a warning.
void ReadPointData(const ByteReader& reader, const DataLayout& layout, const PointAxes& axes,
                   const std::vector<std::string>& labels, PointSlots* slots, MarkerRecording* recording) {
  const std::vector<int>& marker_slot = slots->marker_slot;
  const std::vector<int>& other_slot = slots->other_slot;
  long non_finite = 0;  // samples whose residual says valid but whose coordinates are not finite
  std::string first_non_finite;
  for (long f = 0; f < layout.num_frames; ++f) {
    const size_t frame_offset = layout.data_offset + static_cast<size_t>(f) * layout.frame_bytes;
    for (long i = 0; i < layout.num_points; ++i) {
      if (marker_slot[i] < 0 && other_slot[i] < 0) continue;
      const size_t o = frame_offset + static_cast<size_t>(i) * layout.point_bytes;
      Eigen::Vector3d p;
      bool valid;
      if (layout.is_float) {
        p = Eigen::Vector3d(reader.F32Unchecked(o), reader.F32Unchecked(o + 4), reader.F32Unchecked(o + 8));
        const double residual = reader.F32Unchecked(o + 12);
        valid = residual >= 0;  // false for NaN too
      } else {
        p = Eigen::Vector3d(reader.I16Unchecked(o), reader.I16Unchecked(o + 2), reader.I16Unchecked(o + 4)) * layout.scale;
        valid = reader.I16Unchecked(o + 6) >= 0;
      }
      if (valid && !p.allFinite()) {
        // A residual that says "valid" with an infinite or NaN coordinate: a broken sample, not a gap.
        if (non_finite == 0) first_non_finite = labels[i] + " in frame " + std::to_string(layout.first_frame + f);
        ++non_finite;
        valid = false;
      }
      if (marker_slot[i] >= 0) {
        if (valid) recording->SetPosition(static_cast<int>(f), marker_slot[i], axes.world_from_file * (p * axes.metres_per_unit));
      } else {
        NonMarkerPoint& other = slots->others[other_slot[i]];
        if (valid) other.values[f] = other.kind == PointKind::kModeled ? Eigen::Vector3d(axes.world_from_file * (p * axes.metres_per_unit)) : p;
      }
    }
  }
  recording->mutable_non_marker_points() = std::move(slots->others);
  if (non_finite > 0) {
    LogWarning(reader.source() + ": " + CountOf(non_finite, "point sample") + " marked valid with an infinite or NaN coordinate (first: " +
               first_non_finite + ") read as gaps: the file is damaged there");
  }
}

// Events on the recording's clock (EVENT:TIMES, LABELS, CONTEXTS).
void ReadEvents(const ParameterSection& parameters, const DataLayout& layout, MarkerRecording* recording) {
  const Parameter* times_parameter = parameters.Find("EVENT", "TIMES");
  const long used = parameters.FirstUnsigned("EVENT", "USED").value_or(0);
  if (times_parameter == nullptr || used <= 0) return;
  const auto times = parameters.Floats(*times_parameter);
  const auto event_labels = parameters.StringList("EVENT", "LABELS");
  const auto contexts = parameters.StringList("EVENT", "CONTEXTS");
  const double clock_offset = static_cast<double>(layout.first_frame - 1) / layout.rate;
  for (long e = 0; e < used && static_cast<size_t>(2 * e + 1) < times.size(); ++e) {
    RecordingEvent event;
    event.time = 60.0 * times[2 * e] + times[2 * e + 1] - clock_offset;
    if (static_cast<size_t>(e) < event_labels.size()) event.label = event_labels[e];
    if (static_cast<size_t>(e) < contexts.size()) event.context = contexts[e];
    recording->mutable_events().push_back(std::move(event));
  }
}

// The subject's knee and ankle widths as Plug-in Gait keeps them (PROCESSING group, millimetres), and
// its body mass.
// Nexus writes 0 for a width the operator did not enter; values outside 20-300 mm are not widths
// of an adult or child joint and are left out with a note.
void ReadSubjectWidths(const ParameterSection& parameters, MarkerRecording* recording) {
  auto& metadata = recording->mutable_metadata();
  const struct {
    const char* parameter;
    const char* name;
  } widths[] = {{"RKNEEWIDTH", "knee_width_r"}, {"LKNEEWIDTH", "knee_width_l"},  // names upper case
                {"RANKLEWIDTH", "ankle_width_r"}, {"LANKLEWIDTH", "ankle_width_l"}};
  for (const auto& w : widths) {
    const std::optional<double> mm = parameters.FirstFloat("PROCESSING", w.parameter);
    if (!mm || *mm == 0.0) continue;
    if (std::isfinite(*mm) && *mm >= 20.0 && *mm <= 300.0) {
      recording->set_subject_measurement(w.name, *mm / 1000.0);
    } else {
      metadata[std::string("c3d.ignored.PROCESSING:") + w.parameter] = FormatDouble(*mm) + " (not a width in mm)";
    }
  }
  // The body mass Plug-in Gait keeps beside them (PROCESSING:Bodymass, kg; 0 = not entered).
  const std::optional<double> kg = parameters.FirstFloat("PROCESSING", "BODYMASS");
  if (kg && *kg != 0.0) {
    if (std::isfinite(*kg) && *kg >= 10.0 && *kg <= 300.0) {
      recording->set_subject_measurement("body_mass", *kg);
    } else {
      metadata["c3d.ignored.PROCESSING:BODYMASS"] = FormatDouble(*kg) + " (not a body mass in kg)";
    }
  }
}

// What the file says about itself: source format, units, axes, skipped analog data, the C3D storage
// and the manufacturer, the subject's widths and names.
void SetSourceDescription(const ByteReader& reader, const ParameterSection& parameters, const DataLayout& layout,
                          const PointAxes& axes, MarkerRecording* recording) {
  recording->set_source_format(RecordingFormat::kC3d);
  recording->set_source_units(axes.units);
  recording->set_source_up_axis(axes.up);
  recording->set_skipped_analog(layout.analog_used ? static_cast<int>(*layout.analog_used) : 0,
                                layout.analog_rate && std::isfinite(*layout.analog_rate) ? *layout.analog_rate : 0.0);
  auto& metadata = recording->mutable_metadata();
  metadata["c3d.processor"] = C3dProcessorToString(reader.processor());
  metadata["c3d.storage"] = layout.is_float ? "float" : "integer";
  metadata["c3d.point_scale"] = FormatDouble(layout.scale);
  metadata["c3d.first_frame"] = std::to_string(layout.first_frame);
  metadata["c3d.points"] = std::to_string(layout.num_points);
  metadata["c3d.units"] = axes.units_text;
  metadata["c3d.y_screen"] = parameters.String("POINT", "Y_SCREEN");
  std::string manufacturer = parameters.String("MANUFACTURER", "COMPANY");
  for (const char* field : {"SOFTWARE", "VERSION_LABEL"}) {
    const std::string s = parameters.String("MANUFACTURER", field);
    if (!s.empty()) manufacturer += (manufacturer.empty() ? "" : " ") + s;
  }
  if (!manufacturer.empty()) metadata["manufacturer"] = manufacturer;
  ReadSubjectWidths(parameters, recording);
  const std::string subjects = parameters.String("SUBJECTS", "NAMES");
  if (!subjects.empty()) metadata["subjects"] = subjects;
}

}  // namespace

MarkerRecording ParseC3d(std::string_view bytes, const std::filesystem::path& source, const C3dReadOptions& options) {
  ByteReader reader(bytes, source.string());
  const std::string& name = reader.source();
  if (bytes.size() < kBlockBytes) {
    ThrowInputError(name, "too short for a C3D file (" + std::to_string(bytes.size()) +
                              " bytes; the header alone is 512)",
                    "The file is probably cut short; copy it again from its source");
  }
  const ParameterBounds bounds = LocateParameters(reader, bytes);
  const ParameterSection parameters(reader, bounds.start, bounds.end);
  const C3dHeader header = ReadHeader(reader);
  DataLayout layout;
  ReadPointFormat(name, parameters, header, &layout);
  ReadFrameRange(parameters, header, &layout);
  ReadAnalogWords(name, parameters, header, &layout);
  CheckDataSection(reader, bytes, &layout);
  const PointAxes axes = ReadUnitsAndAxes(name, parameters, options);
  const std::vector<std::string> labels = ReadPointLabels(name, parameters, layout.num_points);
  PointSlots slots = AssignPoints(parameters, labels, layout, options.keep_non_marker_points);
  MarkerRecording recording(slots.marker_names, layout.rate, static_cast<int>(layout.num_frames), source);
  for (long f = 0; f < layout.num_frames; ++f) {
    recording.SetFrameNumber(static_cast<int>(f), static_cast<int>(layout.first_frame + f));
  }
  ReadPointData(reader, layout, axes, labels, &slots, &recording);
  ReadEvents(parameters, layout, &recording);
  SetSourceDescription(reader, parameters, layout, axes, &recording);
  return recording;
}

}  // namespace legtrack
