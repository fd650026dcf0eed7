// The model file: YAML (segments, joints with axes and limits, shape parameters, markers) plus a
// PLY surface mesh beside it.
//
// Format (units: metres, radians; frames as in model/leg_model.h):
//   format: legtrack_leg_model
//   version: 1
//   name: parametric
//   mesh: model.ply                # relative to the YAML file
//   standing_height: 0.9345        # pelvis height above the floor at the zero pose
//   anthropometry: {height: 1.75, mass: 70, thigh_length: ..., ...}   # optional provenance
//   segments:                      # root first, every parent before its children
//     - name: pelvis               # the root: name and optional scaling only
//       scaling: {length_axis: [0, 1, 0], length: 0.17, girth: 0.96}
//     - name: thigh_r
//       parent: pelvis
//       origin_in_parent: [0, -0.085, 0]     # the joint centre, parent frame, zero pose
//       rotation_in_parent: [0, 0, 0]        # rotation vector of parent_from_segment at zero
//       scaling: {length_axis: [0, 0, -1], length: 0.43, girth: 0.52}   # optional
//       joints:                              # chain order (body-fixed sequence)
//         - {name: hip_flexion_r, axis: [0, -1, 0], limits: [-0.5236, 2.0944]}
//   markers:
//     - {name: RASI, segment: pelvis, offset: [0.1, -0.12, 0.07]}   # segment frame
//   program: legtrack 0.1.0          # optional, written by the program
//
// Errors (InputError) name the file, line and column and the dotted key: missing key, wrong type,
// unknown key, a negative or zero length or girth, a bad joint name, axis or limit, a parent that is
// not listed before its child, a mesh that cannot be read or does not match the segments.
#pragma once

#include <filesystem>

#include "model/leg_model.h"
#include "model/mesh_ply.h"

namespace legtrack {

// Reads the YAML and its mesh into a validated model.
LegModel ReadLegModel(const std::filesystem::path& yaml_path);
// The YAML part only (the mesh is left empty and `mesh_file` receives the mesh path, resolved
// against the YAML's folder). For tools that want to replace the mesh.
LegModelDefinition ReadLegModelDefinition(const std::filesystem::path& yaml_path,
                                          std::filesystem::path* mesh_file);
// Parses YAML text; `name` stands for the file in messages. Mesh left empty, as above.
LegModelDefinition ParseLegModelDefinition(const std::string& text, const std::string& name,
                                           std::string* mesh_file);

// Writes the YAML to `yaml_path` and the mesh to the same path with extension .ply, together (one
// OutputTransaction: a failure, e.g. a full disk, leaves neither changed; the error names the file
// that failed); returns the mesh path. Reading them back gives an equal definition. InputError before
// writing for a path that is a folder or cannot be written, and for a `yaml_path` ending in .ply.
std::filesystem::path WriteLegModel(const std::filesystem::path& yaml_path, const LegModel& model,
                                    PlyEncoding encoding = PlyEncoding::kBinary);
// The YAML text of a definition, naming `mesh_file` as its mesh.
std::string LegModelDefinitionToYaml(const LegModelDefinition& definition, const std::string& mesh_file);

}  // namespace legtrack
