// People in an image, found by OpenCV's HOG person detector (Dalal and Triggs, "Histograms of
// Oriented Gradients for Human Detection", CVPR 2005: the linear SVM OpenCV ships as
// HOGDescriptor::getDefaultPeopleDetector, trained on upright pedestrians; no model file needed).
// The first pose's floor search uses the boxes where the colour contrast of a person-sized box does
// not stand out (a black-clad person on a black treadmill): docs/METHODS.md#track-the-first-pose-trackfirst_poseh-trackregion_scoreh.
#pragma once

#include <vector>

#include "core/image.h"

namespace legtrack {

class OptionVisitor;

struct PersonDetectorOptions {
  // Detect at all (false: no boxes, the floor search uses its contrast score alone).
  bool enabled = true;
  // The image is scaled to this many rows before detection (>= 128, the detector's window): the
  // detector finds people 128 px and taller at that scale, so 480 finds a person a quarter of the
  // image high and up. Default 480.
  int rows = 480;
  // Boxes whose SVM score is below this are dropped (the score's scale: about 0-3; OpenCV's own
  // example keeps every box above 0). Default 0.3.
  double min_score = 0.3;
  // Aperture of the median filter run on the grey image before detection, pixels (odd, 3 or 5 as
  // OpenCV's medianBlur takes them on 8-bit images; 0 or 1: none). Impulse noise (pixels replaced by
  // random values, as in the paper's noisy sessions) breaks the gradients the detector's histograms
  // are made of; the median removes it and keeps the person's outline. Default 3.
  int median_aperture = 3;
  void Validate() const;
};
void VisitFields(PersonDetectorOptions& options, OptionVisitor& visit);

struct PersonBox {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pixels of the full image; the detector's window holds
                                          // the person with a margin of about 1/8 of its height
  double score = 0.0;                     // the SVM's
};

// The boxes of the people in `image` (1 or 3 channels), best first, overlapping boxes merged as OpenCV
// does (its group threshold 2). Empty when options.enabled is false.
std::vector<PersonBox> DetectPeople(const ImageU8& image, const PersonDetectorOptions& options = {});

// Intersection over union of two boxes, in [0, 1].
double BoxIoU(const PersonBox& a, const PersonBox& b);

}  // namespace legtrack
