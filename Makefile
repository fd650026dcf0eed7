# Top-level entry points. `make demo` and `make test` work on a fresh Debian 12 machine as root:
# they install the missing Debian packages, configure, build and run.
BUILD_DIR ?= build
ASAN_DIR ?= build-asan
JOBS ?= $(shell nproc)
OUT ?= out/demo
CMAKE_ARGS ?=
# ccache keys on relative paths below the checkout, so clones in other folders (CI) share its cache.
export CCACHE_BASEDIR := $(CURDIR)

.PHONY: all deps configure build test test-fast test-asan demo bench clean

all: build

deps:
	@./scripts/install-deps.sh

$(BUILD_DIR)/build.ninja:
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

configure: deps $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The fast loop while editing: only the cases labelled `unit` (library code on data the test makes
# itself; no tool runs, no shared data, no whole sessions). Labels: cmake/LegtrackHelpers.cmake.
test-fast: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -L '^unit$$'

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer (no benchmarks), except those
# labelled `real_data` (the shared recordings, images and videos: about 30% of the sanitized test
# time, 81 cases, through the same parsers and solvers that the unit cases on data the tests make
# keep sanitized; `make test` runs them) and those labelled `heavy` (legtrack_add_test LABEL): the end-to-end cube calibration renders and detects 200
# images at 1280x1024, about a minute in Release and several times that under the sanitizers; `make
# test` runs it. Run it sanitized on its own with `cd $(ASAN_DIR) && ctest -L heavy`.
# Also left out: single test cases of executables that are otherwise quick (ASAN_SKIP, joined into
# ASAN_EXCLUDE, a ctest -E regex), each the slow repetition of code paths that a faster test named
# beside it keeps sanitized (times: sanitized, the fresh-clone CI run; `make test` runs them all).
# - 220 s (10 s in Release): 30 IK runs with the joint fits, the lumbar free; covered by
#   ConvertReal.FreeLumbarCoordinatesAreWrittenToTheMot, ConvertReal.AddBioIkCommandLineFreesTheLumbarUnlessLocked
#   and the osim_test free-lumbar Jacobian checks.
ASAN_SKIP += ConvertReal.TierAWithAFreeLumbar
# - 80 s: 30 IK runs, anatomical markers, both joint-target estimators, on the real trials; covered by
#   InverseKinematics.JointTermsOnSimulatedMarkersOfTheExactChain (both estimators on the exact chain)
#   and ConvertReal.AddBioIkCommandLineFreesTheLumbarUnlessLocked (the sphere / cylinder fits on a real trial).
ASAN_SKIP += ConvertReal.TierAWithAddBiomechanicsJointTerms
# - 68 s: 20 IK runs with the joint fits, the pelvis held at the reference's; covered by
#   InverseKinematics.HeldPelvisStaysAtEachFramesStartPose (lock_pelvis, start poses) and the tests above.
ASAN_SKIP += ConvertReal.TierAWithAddBiomechanicsPelvisHeld
# - 57 s: the cube views rendered and detected at 1280x1024; covered by the same check at 640x480,
#   Simulate.CubeViewsAt640x480AreDetectedWhereTheTrueRigProjectsTheCorners.
ASAN_SKIP += Simulate.CubeViewsAreDetectedWhereTheTrueRigProjectsTheCorners
# - 35 s: 4 calibrations and their pixel uncertainty and warnings; covered by
#   PixelUncertainty.FirstOrderSigmaAgreesWithAMonteCarloOfTheIntrinsics (the same centre-only scene
#   calibrated, warnings included) and PixelUncertainty.RegionNamesAndBadOptions.
ASAN_SKIP += PixelUncertainty.WarnsForATargetOnlyInTheImageCentreNotForOneCoveringTheImage
# - 32 s: edge-line refinement at decimation 1 and 2; covered by the cube views at 640x480 above
#   (edge lines, decimation 1), TargetGenerator.PrintedAprilGridDecodesWithTheBorder2Family (edge
#   lines, decimation 2) and TagDetector.CornerBiasIsBelowATenthOfAPixelAtDecimation1.
ASAN_SKIP += TagDetector.EdgeLineRefinementDoesNotMakeCornersWorse
# - 21 s: the library's corners at decimation 2; covered by the decimation-1 case (refine_edges on and
#   off) and TargetGenerator.PrintedAprilGridDecodesWithTheBorder2Family (decimation 2).
ASAN_SKIP += TagDetector.CornerBiasIsBelowATenthOfAPixelAtDecimation2
# - 22 s: three sessions (1 and 2 threads, another seed) compared; covered by the cube views at
#   640x480 above (a session on every core), Simulate.EveryDisturbancePresetChangesTheFractionItPromises
#   (boxes50) and TexturedScene.SameSeedGivesIdenticalImagesForAnyThreadCount.
ASAN_SKIP += Simulate.SameSeedGivesByteIdenticalSessionsWhateverTheThreadCount
# - 22 s: two calibrations of the synthetic cube (ours and from the truth), compared with OpenCV's;
#   covered by CalibrationIo.LibraryEntryPointWritesEverythingFromDetectionFiles (floor frame, wand
#   check, covariance), Calibration.NoiseFreeTruthHasZeroResidual (started at the truth) and
#   Calibration.RejectsAndReportsOutliers.
ASAN_SKIP += Calibration.SyntheticCubeMatchesTheNoiseLimitedOptimumAndBeatsOpenCv
# - 28 s: legtrack-fit run as a tool on a simulated session (the search, the candidates, the
#   tracker's rounds); covered by FirstPose.FoundWithoutHelpOnACleanSessionNearTheTruthAndTrackingStartsFromIt
#   (the same library call, its outputs read back) and FirstPose.BadInputIsRefusedBeforeAnythingIsWritten.
ASAN_SKIP += FirstPoseTool.WritesThePoseTheTrackerReadsAndExitsTwoOnBadInput
# - 22 s in Release: legtrack-fit run as a tool on the static and height routes (a scaling, a
#   first-pose search); covered by FitModel.FromTheStaticTrialNearTheTruthWithItsResidualsAndTheTrackerReadsIt
#   and FitModel.BadRoutesAndBadStaticTrialsAreRefusedBeforeAnythingIsWritten (the same library calls).
ASAN_SKIP += FitTool.TheStaticAndHeightRoutesWriteTheModelAndBadRoutesExitTwoWritingNothing
# - 10 s in Release: the scan fit of a simulated session's 35k-point truth scan read from its file;
#   covered by ScanFit.RecoversTheSubjectsJointCentresAndLengthsFromTheGenericModel (the same fit on
#   20k points) and ScanCloud.ReadsPlyCloudsMeshesAndPcdAndRefusesBadFiles (the file).
ASAN_SKIP += ScanFit.ASimulatedSessionsTruthScanGivesItsSubject
# - 7 s in Release: the fit stage with --refine-shape (two first-pose searches and the shape fit);
#   covered by ShapeFit.RecoversLengthsAndGirthsFromAWrongStart (the shape fit) and the FirstPose cases.
ASAN_SKIP += FitModel.RefineShapeBringsAModelSixPercentLongNearerTheSubject
# - 70, 71 and 42 s (the fresh-clone CI run): the shape fit from the images, 50 rounds over three
#   frames of four 640x480 views each; the same fit path stays sanitized in
#   ShapeFit.LeavesOutACameraWithoutThePerson (29 s) and ShapeFit.RefusesBadInput.
ASAN_SKIP += ShapeFit.RecoversLengthsAndGirthsFromAWrongStart
ASAN_SKIP += ShapeFit.FitsThePosesToo
ASAN_SKIP += ShapeFit.KeepsARightModel
empty :=
space := $(empty) $(empty)
# - The bad-input suite (tests/bad_input, 625 tool runs on bad input, small disks and killed runs;
#   about 3 minutes in Release): not yet timed under the sanitizers, where every tool start costs
#   more; left out until it is, so that the CI run stays under 30 minutes (`make test` runs it).
# - The pipeline runner's reruns and parallel runs: each starts the (sanitized) stage programs a dozen
#   times over; the runner's own code (reading, planning, hashing, stamps, a killed run, every
#   malformed file) stays sanitized in PipelineRun.MalformedPipelinesAreReportedWithTheirPlaceAndNothingRuns,
#   PipelineRun.AKilledRunResumesWithTheStageItWasIn and PipelineRun.AFolderItDidNotMakeIsNeverUsedOrDeleted.
ASAN_SKIP += PipelineRun.AnUntouchedRerunRunsNothingAndAChangeRerunsExactlyWhatDependsOnIt
ASAN_SKIP += PipelineRun.ParallelStagesGiveWhatOneAtATimeGives
# - 24 s in Release, mostly Snakemake's own start-up per rule: the --stage path it calls is the runner's
#   one-stage selection, whose planning and stamps the cases above keep sanitized.
ASAN_SKIP += PipelineRun.TheSnakemakeExportRunsTheSameStagesWithTheSameHashes
# - 27 s in Release: the three shipped pipelines planned (each stage program asked for its options);
#   the same planning stays sanitized in the malformed-file case above.
ASAN_SKIP += PipelineRun.TheShippedPipelinesAreValid
# - The run report's tests (tests/pipelines/report_test.py): Python over a run folder that the
#   (sanitized) stage programs make, a session simulated, calibrated, fitted and tracked; the programs
#   are sanitized by their own tests and the report has no C++ (`make test` runs them).
ASAN_SKIP_PATTERNS += ^Report\.
ASAN_SKIP_PATTERNS += ^(All|Calibrate|Convert|Model|Prior|Simulate)/
ASAN_EXCLUDE ?= ^($(subst $(space),|,$(subst .,\.,$(strip $(ASAN_SKIP)))))$$|$(subst $(space),|,$(strip $(ASAN_SKIP_PATTERNS)))
test-asan: deps
	cmake -S . -B $(ASAN_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release -DLEGTRACK_SANITIZE=ON -DLEGTRACK_BUILD_BENCH=OFF
	cmake --build $(ASAN_DIR) -j $(JOBS)
	cd $(ASAN_DIR) && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --output-on-failure -j $(JOBS) -LE '^(heavy|real_data)$$' -E '$(ASAN_EXCLUDE)'

# The demo pipeline (pipelines/demo.yaml) into $(OUT); run again, it reruns only what changed.
demo: build
	$(BUILD_DIR)/bin/legtrack-run pipelines/demo.yaml --out $(OUT)

bench: build
	./scripts/bench.sh $(BUILD_DIR)/bin

clean:
	rm -rf $(BUILD_DIR) $(ASAN_DIR)
