#include "clients/leap/json_fields.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

namespace democap::leap::internal {
namespace {

using Eigen::Vector3d;
using nlohmann::json;

// Leap prints unit vectors with 6 significant digits; anything further off is
// not a direction.
constexpr double kUnitTolerance = 1e-3;

std::string Cat(std::string_view a, std::string_view b) {
  std::string s(a);
  s += b;
  return s;
}

}  // namespace

std::string FieldPath(std::string_view path, std::string_view key) {
  return Cat(Cat(path, "."), key);
}

std::string Index(std::string_view array, size_t i) {
  std::string s(array);
  s += '[';
  s += std::to_string(i);
  s += ']';
  return s;
}

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

Result<const json*> Field(const json& obj, std::string_view path, const char* key) {
  auto it = obj.find(key);
  if (it == obj.end()) return InvalidArgument(FieldPath(path, key) + ": missing");
  return &*it;
}

Result<double> GetNumber(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_number()) {
    return InvalidArgument(FieldPath(path, key) + ": expected a number, got " + v->type_name());
  }
  const double d = v->get<double>();
  if (!std::isfinite(d)) return InvalidArgument(FieldPath(path, key) + ": not finite");
  return d;
}

Result<double> GetFraction(const json& obj, std::string_view path, const char* key) {
  double d;
  LEAP_ASSIGN_OR_RETURN(d, GetNumber(obj, path, key));
  if (d < 0.0 || d > 1.0) {
    return InvalidArgument(FieldPath(path, key) + ": " + Num(d) + " is outside [0, 1]");
  }
  return d;
}

Result<int64_t> GetInt(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (v->is_number_unsigned()) {
    if (v->get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      return InvalidArgument(FieldPath(path, key) + ": integer too large");
    }
    return static_cast<int64_t>(v->get<uint64_t>());
  }
  if (!v->is_number_integer()) {
    return InvalidArgument(FieldPath(path, key) + ": expected an integer, got " +
                           (v->is_number() ? std::string("a fraction") : v->type_name()));
  }
  return v->get<int64_t>();
}

Result<std::string> GetString(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_string()) {
    return InvalidArgument(FieldPath(path, key) + ": expected a string, got " + v->type_name());
  }
  return v->get<std::string>();
}

Result<bool> GetBool(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_boolean()) {
    return InvalidArgument(FieldPath(path, key) + ": expected true or false, got " +
                           v->type_name());
  }
  return v->get<bool>();
}

Result<Vector3d> GetVec3(const json& obj, std::string_view path, const char* key) {
  const json* v;
  LEAP_ASSIGN_OR_RETURN(v, Field(obj, path, key));
  if (!v->is_array() || v->size() != 3) {
    return InvalidArgument(FieldPath(path, key) + ": expected an array of 3 numbers, got " +
                           (v->is_array() ? std::string("an array of ") + std::to_string(v->size())
                                          : std::string(v->type_name())));
  }
  Vector3d out;
  for (size_t i = 0; i < 3; ++i) {
    const json& c = (*v)[i];
    if (!c.is_number()) {
      return InvalidArgument(Index(FieldPath(path, key), i) + ": expected a number, got " +
                             c.type_name());
    }
    out[static_cast<Eigen::Index>(i)] = c.get<double>();
    if (!std::isfinite(out[static_cast<Eigen::Index>(i)])) {
      return InvalidArgument(Index(FieldPath(path, key), i) + ": not finite");
    }
  }
  return out;
}

Result<std::optional<Vector3d>> GetOptionalVec3(const json& obj, std::string_view path,
                                                const char* key) {
  if (!obj.contains(key)) return std::optional<Vector3d>();
  Vector3d v;
  LEAP_ASSIGN_OR_RETURN(v, GetVec3(obj, path, key));
  return std::optional<Vector3d>(v);
}

Result<Vector3d> GetUnitVec3(const json& obj, std::string_view path, const char* key) {
  Vector3d v;
  LEAP_ASSIGN_OR_RETURN(v, GetVec3(obj, path, key));
  const double n = v.norm();
  if (std::abs(n - 1.0) > kUnitTolerance) {
    return InvalidArgument(FieldPath(path, key) + ": not a unit vector (length " + Num(n) + ")");
  }
  return Vector3d(v / n);
}

}  // namespace democap::leap::internal
