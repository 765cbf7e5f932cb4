#include "bench/markdown_reporter.h"

#include <ctime>
#include <fstream>
#include <thread>

#include <fmt/format.h>

namespace surfsup::bench {

CollectingReporter run_benchmarks(std::vector<char*>& args) {
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  CollectingReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  return rep;
}

std::string take_md_option(int argc, char** argv, std::vector<char*>& rest) {
  std::string md;
  rest.clear();
  for (int i = 0; i < argc; ++i) {
    if (std::string(argv[i]) == "--md" && i + 1 < argc) {
      md = argv[++i];
      continue;
    }
    rest.push_back(argv[i]);
  }
  return md;
}

std::string command_line(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    s += argv[i];
  }
  return s;
}

std::string machine_summary() {
  std::string cpu = "unknown CPU";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  char date[32];
  std::time_t t = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
  return fmt::format("{}, {} hardware threads, GCC {}.{}, {}", cpu, std::thread::hardware_concurrency(), __GNUC__,
                     __GNUC_MINOR__, date);
}

}  // namespace surfsup::bench
