// A small command-line parser shared by democap-server and democap: long
// options (--name VALUE, --name=VALUE, boolean --name), positionals, and a
// --help text generated from the declarations, so help always tells the truth.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "server/common/status.h"

namespace democap {

class Flags {
 public:
  Flags(std::string usage, std::string summary);

  // Declares an option. `value_name` empty: a boolean switch.
  void Add(const std::string& name, const std::string& value_name, const std::string& default_value,
           const std::string& help);

  // Parses argv[first..]. INVALID_ARGUMENT naming an unknown option or a
  // missing value. `--help`/`-h` sets help_requested().
  Status Parse(int argc, char** argv, int first = 1);
  // Reads "name = value" lines (# comments) for options not given on the command line.
  // NOT_FOUND when it cannot be opened; else as LoadConfigText.
  Status LoadConfigFile(const std::string& path);
  // The same lines from memory; INVALID_ARGUMENT "`path`:LINE: ..." for a
  // line without '=' or an unknown option.
  Status LoadConfigText(const std::string& text, const std::string& path);

  std::string Get(const std::string& name) const;
  bool GetBool(const std::string& name) const;
  Result<double> GetDouble(const std::string& name) const;
  Result<int64_t> GetInt(const std::string& name) const;
  bool IsSet(const std::string& name) const;  // given on the command line or in a config file
  const std::vector<std::string>& positionals() const { return positionals_; }
  bool help_requested() const { return help_; }
  std::string Help() const;

 private:
  struct Option {
    std::string value_name, default_value, help, value;
    bool set = false;
  };
  std::string usage_, summary_;
  std::vector<std::string> order_;
  std::map<std::string, Option> options_;
  std::vector<std::string> positionals_;
  bool help_ = false;
};

}  // namespace democap
