// Small readers of the KRL and URScript the emitters write, independent of
// the emitters' code: the motions in order (axis values in radians), whether
// each ends in an exact stop, the servoj times, and the subroutine calls
// after each motion. Used by the emitter and end-to-end tests.
#pragma once

#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace democap::robot::testing {

struct ReadCall {
  std::string name;  // GRIPPER_CLOSE, gripper_close, SCREW_SPINDLE, ...
  std::vector<double> args;
};

struct ReadMotion {
  std::vector<double> axes_rad;  // the controller's axis values
  bool exact = true;             // KRL: no C_PTP
  double t_s = 0;                // URScript servoj: t
  std::vector<ReadCall> calls;   // issued after this motion
};

struct ReadProgram {
  std::vector<ReadMotion> motions;
  std::string error;  // empty when it read
};

inline std::string Trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

inline std::vector<double> Numbers(const std::string& s) {
  std::vector<double> out;
  const char* p = s.c_str();
  while (*p) {
    char* end = nullptr;
    const double v = std::strtod(p, &end);
    if (end == p) {
      ++p;
      continue;
    }
    out.push_back(v);
    p = end;
  }
  return out;
}

// A call statement "NAME(a, b)" (ignoring a trailing comment) or nothing.
inline bool ReadCallLine(const std::string& line, const std::vector<std::string>& names,
                         ReadCall* call) {
  for (const auto& n : names) {
    if (line.rfind(n + "(", 0) != 0) continue;
    const auto close = line.find(')');
    call->name = n;
    call->args = Numbers(line.substr(n.size() + 1, close - n.size() - 1));
    return true;
  }
  return false;
}

inline ReadProgram ReadKrl(const std::string& src, const std::string& dat) {
  ReadProgram out;
  std::map<int, std::vector<double>> points;
  std::istringstream d(dat);
  for (std::string line; std::getline(d, line);) {
    line = Trim(line);
    if (line.rfind("DECL E6AXIS XP", 0) != 0) continue;
    const int n = std::atoi(line.c_str() + 14);
    std::vector<double> a;
    for (int j = 1; j <= 6; ++j) {
      const auto at = line.find("A" + std::to_string(j) + " ");
      if (at == std::string::npos) {
        out.error = "XP" + std::to_string(n) + " has no A" + std::to_string(j);
        return out;
      }
      a.push_back(std::strtod(line.c_str() + at + 3, nullptr) * M_PI / 180.0);
    }
    points[n] = a;
  }
  std::istringstream s(src);
  for (std::string line; std::getline(s, line);) {
    line = Trim(line);
    if (line == "END") break;  // the main program's end; the subroutines follow
    if (line.rfind("PTP XP", 0) == 0) {
      const int n = std::atoi(line.c_str() + 6);
      if (!points.count(n)) {
        out.error = "PTP XP" + std::to_string(n) + " not declared in the .dat";
        return out;
      }
      ReadMotion m;
      m.axes_rad = points[n];
      m.exact = line.find("C_PTP") == std::string::npos;
      out.motions.push_back(m);
      continue;
    }
    ReadCall call;
    if (ReadCallLine(line, {"GRIPPER_CLOSE", "GRIPPER_OPEN", "SCREW_SPINDLE"}, &call)) {
      if (out.motions.empty()) {
        out.error = "a call before the first motion";
        return out;
      }
      out.motions.back().calls.push_back(call);
    }
  }
  return out;
}

inline ReadProgram ReadUrScript(const std::string& script) {
  ReadProgram out;
  std::istringstream s(script);
  for (std::string line; std::getline(s, line);) {
    line = Trim(line);
    const bool movej = line.rfind("movej([", 0) == 0, servoj = line.rfind("servoj([", 0) == 0;
    if (movej || servoj) {
      const auto open = line.find('['), close = line.find(']');
      ReadMotion m;
      m.axes_rad = Numbers(line.substr(open + 1, close - open - 1));
      if (servoj) m.t_s = std::strtod(line.c_str() + line.find("t=") + 2, nullptr);
      out.motions.push_back(m);
      continue;
    }
    ReadCall call;
    if (ReadCallLine(line, {"gripper_close", "gripper_open", "screw_spindle"}, &call)) {
      if (out.motions.empty()) {
        out.error = "a call before the first motion";
        return out;
      }
      out.motions.back().calls.push_back(call);
    }
  }
  return out;
}

}  // namespace democap::robot::testing
