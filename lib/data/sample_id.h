#pragma once

// Which sample a prediction or an error belongs to: a header of its own so that results and
// reports name samples without the tensors of data/sample.h.

#include <string>
#include <vector>

namespace mvpose::data {

struct SampleId {
  std::string dataset;               ///< "h36m", "totalcapture", ...
  std::string subject;               ///< "S9", "s1"
  std::string action;                ///< action without the trial: "Directions", "acting"
  int trial = 0;                     ///< 1-based trial of the action (0 when the format has none)
  int frame = 0;                     ///< 0-based frame index in the sequence
  std::vector<std::string> cameras;  ///< camera names, in view order

  /// "S9/Directions-1/frame 000064" for logs and error messages.
  std::string to_string() const;
};

}  // namespace mvpose::data
