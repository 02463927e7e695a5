// Reading typed fields of a Leap JSON document, every error naming the field
// by its path ("pinch.json: frames[3].hands[0].palmNormal: not a unit vector
// (length 1.2)"). Internal to clients/leap: the recording reader
// (leap_json.cc) and the hand conversion (hand_conversion.cc) share it.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include <nlohmann/json_fwd.hpp>

#include "server/common/status.h"

#define LEAP_CONCAT_INNER(a, b) a##b
#define LEAP_CONCAT(a, b) LEAP_CONCAT_INNER(a, b)
#define LEAP_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()
// `lhs = value of expr`, or returns expr's Status from the enclosing function.
#define LEAP_ASSIGN_OR_RETURN(lhs, expr) \
  LEAP_ASSIGN_OR_RETURN_IMPL(LEAP_CONCAT(leap_result_, __LINE__), lhs, expr)

namespace democap::leap::internal {

std::string FieldPath(std::string_view path, std::string_view key);  // "path.key"
std::string Index(std::string_view array, size_t i);                 // "array[i]"
std::string Num(double v);  // for messages: up to 10 significant digits

// Each Get* reads obj[key] and fails with INVALID_ARGUMENT naming path.key
// when it is missing, of another JSON type, not finite, or out of the range
// its comment gives.
Result<const nlohmann::json*> Field(const nlohmann::json& obj, std::string_view path,
                                    const char* key);
Result<double> GetNumber(const nlohmann::json& obj, std::string_view path, const char* key);
// A number in [0, 1] (strengths, confidence).
Result<double> GetFraction(const nlohmann::json& obj, std::string_view path, const char* key);
Result<int64_t> GetInt(const nlohmann::json& obj, std::string_view path, const char* key);
Result<std::string> GetString(const nlohmann::json& obj, std::string_view path, const char* key);
Result<bool> GetBool(const nlohmann::json& obj, std::string_view path, const char* key);
// An array of 3 finite numbers.
Result<Eigen::Vector3d> GetVec3(const nlohmann::json& obj, std::string_view path, const char* key);
// As GetVec3; empty when the key is absent.
Result<std::optional<Eigen::Vector3d>> GetOptionalVec3(const nlohmann::json& obj,
                                                       std::string_view path, const char* key);
// A direction: unit length within 1e-3 (Leap prints 6 significant digits),
// returned normalised.
Result<Eigen::Vector3d> GetUnitVec3(const nlohmann::json& obj, std::string_view path,
                                    const char* key);

}  // namespace democap::leap::internal
