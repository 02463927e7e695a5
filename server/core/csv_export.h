// The seed's CSV record (capture framework §II-G): one row per stored frame
// with time stamp, palm poses, finger poses, finger contact values, object
// poses and object grasped value. Column names are in docs/csv.md.
#pragma once

#include <string>
#include <vector>

#include "democap/v1/scene.pb.h"

namespace democap::core {

class CsvExporter {
 public:
  // `parts`: the assembly's instance names, in column order.
  explicit CsvExporter(std::vector<std::string> parts);

  // The header row, '\n'-terminated.
  std::string Header() const;
  // One row for `frame`, '\n'-terminated. A hand not tracked in the frame
  // leaves its cells empty; a part missing from the frame likewise.
  std::string Row(const democap::v1::Frame& frame) const;
  size_t columns() const;

 private:
  std::vector<std::string> parts_;
};

}  // namespace democap::core
