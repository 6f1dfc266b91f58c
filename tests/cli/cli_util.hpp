// What the CLI tests share: running `seamstream ARGS` as a user does and reading what it wrote.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <string>

namespace cli_util {

namespace fs = std::filesystem;

struct Result {
  int code;
  std::string out, err;
};

/// A directory of this test process's own: /tmp/NAME_PID, made if missing.
inline fs::path test_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

/// A file's bytes ("" when it cannot be read). Through the stream buffer in one call: the test programs
/// compile at -O0 under the sanitizers, where a string built from istreambuf_iterator took a call a
/// character and was 40-60% of some tests' CPU (Trust.NoCommandWritesOverItsInput, 2026-12-25).
inline std::string slurp(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  std::ostringstream s;
  if (i && i.peek() != std::ifstream::traits_type::eof()) s << i.rdbuf();
  return s.str();
}

/// `env seamstream ARGS` through the shell, its standard output and error kept in `dir`; env: assignments
/// put before the command ("A=1 B=2 "). The exit code, -1 when it did not exit.
inline Result run_cli(const fs::path& dir, const std::string& args, const std::string& env = "") {
  const fs::path o = dir / "stdout", e = dir / "stderr";
  const std::string cmd = env + std::string(SEAMSTREAM_CLI) + " " + args + " >" + o.string() + " 2>" + e.string();
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
}

/// A number in flat JSON ("name":value), NaN when absent.
inline double field(const std::string& json, const std::string& name) {
  std::smatch m;
  const std::regex re("\"" + name + "\":(-?[0-9.eE+-]+)");
  if (!std::regex_search(json, m, re)) return std::nan("");
  return std::stod(m[1]);
}

}  // namespace cli_util
