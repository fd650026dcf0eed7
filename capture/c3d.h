// C3D marker files into MarkerRecording.
//
// Written here from the C3D specification (c3d.org, "The C3D File Format User Guide") because no C3D
// library is packaged for Debian 12 (`apt-cache search c3d` finds none; ezc3d and BTK are not packaged).
//
// What is read:
// - Header block (512 bytes, in the file's byte order): parameter block pointer (byte 1), 0x50 key
//   (byte 2), points per frame, analog words per frame, first/last frame (unsigned 16-bit), scale
//   factor (negative = float storage), data start block, analog samples per frame, frame rate.
// - Parameter section: its header's processor type byte (84 Intel: little-endian IEEE; 85 DEC:
//   little-endian 16-bit integers and VAX F-floats; 86 MIPS/SGI: big-endian IEEE), groups and parameters
//   (negative name lengths mark locked entries, negative ids mark groups), types -1 char, 1 byte,
//   2 int16, 4 float, up to 7 dimensions (FORTRAN order), descriptions skipped.
// - The parameters win over the header where both exist: POINT:USED, SCALE, RATE, DATA_START, UNITS,
//   LABELS + LABELS2, LABELS3, ...; 16-bit counts (USED, FRAMES, DATA_START, header frame numbers) are
//   read unsigned, so up to 65535 frames work without tricks; TRIAL:ACTUAL_START_FIELD and
//   ACTUAL_END_FIELD (two 16-bit words = one 32-bit frame number) then POINT:LONG_FRAMES give longer
//   trials. POINT:USED must agree with the header's point count (InputError otherwise).
// - Data: per frame, X Y Z and the residual word per point, then the analog words
//   (ANALOG:USED x samples per frame, samples = header word 10 or ANALOG:RATE / POINT:RATE), integer
//   (x POINT:SCALE) or float like the points. The analog words are skipped; their count must agree with
//   the header's analog word count (InputError otherwise).
// - Validity: a sample is missing when its residual word is negative (integer: the signed 16-bit word; float:
//   the float, whose integer value holds camera mask and residual) or any coordinate is not finite. The
//   camera mask and residual value themselves are not kept.
// - Units: POINT:UNITS mm, cm or m (StringToLengthUnit); an empty or absent POINT:UNITS is read as mm with
//   a warning (every C3D writer we know defaults to mm); anything else is an InputError.
// - Points listed in POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS, REACTIONS, MODELED (and any pair in
//   POINT:TYPE_GROUPS) become non-marker points with units from POINT:<TYPE>_UNITS; every other point is a
//   marker. Unlabelled points get the name "POINT<n>" (1-based) with a warning.
// - Events: EVENT:TIMES (minutes, seconds pairs), LABELS, CONTEXTS, moved onto the recording's clock
//   (time of the first stored frame = 0, i.e. minus (first frame - 1) / rate).
//
// Every offset read from the file is bounds-checked: a truncated or corrupt file gives an InputError naming
// the file and the byte offset, never an out-of-bounds read.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "capture/marker_recording.h"

namespace legtrack {

// Byte 4 of the parameter section: how numbers are stored.
enum class C3dProcessor { kIntel = 84, kDec = 85, kMips = 86 };
// "intel", "dec", "mips".
std::string C3dProcessorToString(C3dProcessor processor);
// Inverse of C3dProcessorToString; InputError naming `where` and the accepted names otherwise.
C3dProcessor StringToC3dProcessor(const std::string& text, const std::string& where = "");

struct C3dReadOptions {
  // The lab's vertical axis. kAuto: POINT:Y_SCREEN, the axis the file says points up on screen ("+Y" or
  // "-Y" -> Y up, "+Z"/"-Z" -> Z up; the sign is not applied), Z when absent or anything else (with a
  // warning); Z up is the convention of Vicon, Qualisys and Motion Analysis labs.
  UpAxis up_axis = UpAxis::kAuto;
  // Keep the non-marker points (angles, forces, ...). Off saves memory when only markers are wanted.
  bool keep_non_marker_points = true;
};

// Reads a C3D file (see above). Positions become metres in the world frame (z up).
MarkerRecording ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options = {});

// The same from bytes in memory (ReadC3d reads the file once and calls this), e.g. to hash the very
// bytes parsed; `source` names the data in messages (file and byte offset) and becomes
// recording.source().
MarkerRecording ParseC3d(std::string_view bytes, const std::filesystem::path& source,
                         const C3dReadOptions& options = {});

}  // namespace legtrack
