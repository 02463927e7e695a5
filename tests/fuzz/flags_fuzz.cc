// libFuzzer target: the flag and config parser (server/common/flags.h) with
// democap-server's options. The input is a command line and a config file:
// NUL-separated arguments up to the first "\n\n", the config text after it.
// Every accessor is then called on every option, as the mains do.
#include <cstdint>
#include <string>
#include <vector>

#include "server/common/flags.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  const size_t split = in.find("\n\n");
  const std::string line = in.substr(0, split);
  const std::string config = split == std::string::npos ? "" : in.substr(split + 2);

  democap::Flags flags("democap-server [options]", "fuzzed");
  const char* names[] = {"listen",      "db",           "catalog",         "workcells",
                         "log-level",   "tick-threads", "hand-timeout-ms", "max-sessions",
                         "tick-budget", "config"};
  for (const char* n : names) flags.Add(n, "VALUE", "0", "help");
  flags.Add("insecure-remote", "", "", "a switch");

  std::vector<std::string> args{"democap-server"};
  for (size_t p = 0; p <= line.size();) {
    const size_t nul = line.find('\0', p);
    args.push_back(line.substr(p, nul == std::string::npos ? std::string::npos : nul - p));
    if (nul == std::string::npos) break;
    p = nul + 1;
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  if (!flags.Parse(static_cast<int>(args.size()), argv.data()).ok()) return 0;
  if (!config.empty() && !flags.LoadConfigText(config, "fuzz.conf").ok()) return 0;
  for (const char* n : names) {
    (void)flags.Get(n);
    (void)flags.IsSet(n);
    (void)flags.GetDouble(n);
    (void)flags.GetInt(n);
  }
  (void)flags.GetBool("insecure-remote");
  (void)flags.Help();
  return 0;
}
