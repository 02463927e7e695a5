#include "server/common/flags.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace democap {

Flags::Flags(std::string usage, std::string summary)
    : usage_(std::move(usage)), summary_(std::move(summary)) {}

void Flags::Add(const std::string& name, const std::string& value_name,
                const std::string& default_value, const std::string& help) {
  order_.push_back(name);
  options_[name] = Option{value_name, default_value, help, default_value, false};
}

Status Flags::Parse(int argc, char** argv, int first) {
  bool only_positionals = false;
  for (int i = first; i < argc; ++i) {
    std::string arg = argv[i];
    if (only_positionals || arg.size() < 2 || arg[0] != '-') {
      positionals_.push_back(arg);
      continue;
    }
    if (arg == "--") {
      only_positionals = true;
      continue;
    }
    if (arg == "-h" || arg == "--help") {
      help_ = true;
      continue;
    }
    if (arg.rfind("--", 0) != 0)
      return InvalidArgument("unknown option '" + arg + "' (see --help)");
    std::string name = arg.substr(2), value;
    bool has_value = false;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    auto it = options_.find(name);
    if (it == options_.end())
      return InvalidArgument("unknown option '--" + name + "' (see --help)");
    Option& o = it->second;
    if (o.value_name.empty()) {
      if (has_value && value != "true" && value != "false")
        return InvalidArgument("option '--" + name + "' takes no value");
      o.value = has_value ? value : "true";
    } else {
      if (!has_value) {
        if (i + 1 >= argc)
          return InvalidArgument("option '--" + name + "' needs a value " + o.value_name);
        value = argv[++i];
      }
      o.value = value;
    }
    o.set = true;
  }
  return Status::Ok();
}

Status Flags::LoadConfigFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound("config file '" + path + "' cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  return LoadConfigText(text.str(), path);
}

Status Flags::LoadConfigText(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    auto trim = [](std::string s) {
      const char* ws = " \t\r";
      s.erase(0, s.find_first_not_of(ws));
      s.erase(s.find_last_not_of(ws) + 1);
      return s;
    };
    line = trim(line);
    if (line.empty()) continue;
    auto eq = line.find('=');
    if (eq == std::string::npos)
      return InvalidArgument(path + ":" + std::to_string(n) + ": expected 'name = value'");
    std::string name = trim(line.substr(0, eq)), value = trim(line.substr(eq + 1));
    auto it = options_.find(name);
    if (it == options_.end())
      return InvalidArgument(path + ":" + std::to_string(n) + ": unknown option '" + name + "'");
    if (!it->second.set) {
      it->second.value = value;
      it->second.set = true;
    }
  }
  return Status::Ok();
}

std::string Flags::Get(const std::string& name) const {
  auto it = options_.find(name);
  return it == options_.end() ? "" : it->second.value;
}

bool Flags::GetBool(const std::string& name) const { return Get(name) == "true"; }

bool Flags::IsSet(const std::string& name) const {
  auto it = options_.find(name);
  return it != options_.end() && it->second.set;
}

Result<double> Flags::GetDouble(const std::string& name) const {
  std::string v = Get(name);
  char* end = nullptr;
  double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(d))
    return InvalidArgument("--" + name + ": '" + v + "' is not a number");
  return d;
}

Result<int64_t> Flags::GetInt(const std::string& name) const {
  std::string v = Get(name);
  int64_t i = 0;
  auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), i);
  if (v.empty() || ec != std::errc() || p != v.data() + v.size())
    return InvalidArgument("--" + name + ": '" + v + "' is not an integer");
  return i;
}

std::string Flags::Help() const {
  std::ostringstream out;
  out << "usage: " << usage_ << "\n\n" << summary_ << "\n";
  if (!order_.empty()) out << "\noptions:\n";
  for (const auto& name : order_) {
    const Option& o = options_.at(name);
    std::string left = "  --" + name + (o.value_name.empty() ? "" : " " + o.value_name);
    out << left;
    if (left.size() < 28)
      out << std::string(28 - left.size(), ' ');
    else
      out << "\n" << std::string(28, ' ');
    out << o.help;
    if (!o.value_name.empty() && !o.default_value.empty())
      out << " (default: " << o.default_value << ")";
    out << "\n";
  }
  out << "  --help                    show this help\n";
  return out.str();
}

}  // namespace democap
