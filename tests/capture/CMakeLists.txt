legtrack_add_test(capture_test
  SOURCES
    c3d_test.cc
    session_test.cc
    trc_test.cc
  DEPS legtrack::markers legtrack::session
  REAL_DATA "C3dReal.*:Trc.EveryFileInTheSharedFolderReadsAsSourcesStates:Trc.YUpFilesBecomeZUpWithFeetNearTheFloor:Trc.HeaderVariantsAreRead:Trc.RealFilesRoundTripExactlyAndInMillimetresToAFewUlp:Trc.BytesReadersGiveWhatThePathReadersGiveOnRealFiles"
)

# Images and video: a separate executable, as it links OpenCV's imgcodecs/videoio.
legtrack_add_test(capture_io_test
  SOURCES
    session_io_test.cc
  DEPS legtrack::capture_io opencv_core opencv_videoio
)

# Marker sets, scaling, inverse kinematics and conversion.
legtrack_add_test(convert_test
  SOURCES
    convert_marker_set_test.cc
    convert_ik_test.cc
    convert_reference_test.cc
    convert_tier_a_test.cc
    convert_addbio_test.cc
    convert_outputs_test.cc
    convert_bad_input_test.cc
    convert_command_test.cc
    flag_reasons_test.cc
    marker_outliers_test.cc
    options_validate_test.cc
  DEPS legtrack::convert CLI11::CLI11
  E2E "ConvertBadInput.*"
  REAL_DATA "ConvertReal.*:FlagReasonsReal.*:InverseKinematics.ExactOpenSimChainRecoversSimulatedWalking:InverseKinematics.JointTermsOnSimulatedMarkersOfTheExactChain:GapOutliers.AddBiomechanicsWalkingGapEdges"
)
add_dependencies(convert_test legtrack-convert)  # its command-line tests run the program

# OpenSim models as leg models (pugixml also in the test: its forward kinematics is independent).
legtrack_add_test(osim_test
  SOURCES
    osim_model_test.cc
  DEPS legtrack::osim legtrack::model pugixml::pugixml
  REAL_DATA "OsimBadInput.ExtraCoordinateOfNoWeldedBodyIsAnError:OsimRead.TextReadOnceBuildsWhatThePathBuilds:OsimNimbleReading.ExactChainMatchesLowestPowerFirstPolynomials:Models/SharedOsim.*"
)

# Functional joint centres on simulated marker trials (sim/markers.h gives the known centres).
legtrack_add_test(functional_joint_test
  SOURCES
    functional_joint_test.cc
  DEPS legtrack::ik legtrack::sim
)

# AddBiomechanics' sphere / cylinder joint fits on simulated marker trials.
legtrack_add_test(joint_fit_test
  SOURCES
    joint_fit_test.cc
  DEPS legtrack::ik legtrack::model
)

# convert's pictures (render_io runs legtrack-plot, core_io reads them back: imgcodecs, so apart from
# convert_test).
legtrack_add_test(convert_io_test
  SOURCES
    convert_pictures_test.cc
  DEPS legtrack::convert legtrack::render_io legtrack::core_io
  E2E "ConvertPictures.BothPicturesAreWrittenAndShowTheTrial"
)
