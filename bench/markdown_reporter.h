#pragma once
// A Google Benchmark reporter that prints the usual console table and also collects every run,
// so a benchmark binary can write its results as a Markdown table (results/bench/*.md) together
// with the command that produced them.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

namespace surfsup::bench {

class CollectingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs)
      if (!r.error_occurred) runs_.push_back(r);
    ConsoleReporter::ReportRuns(runs);
  }
  const std::vector<Run>& runs() const { return runs_; }

 private:
  std::vector<Run> runs_;
};

// Removes "--md <file>" from the command line: returns <file> ("" if absent) and fills `rest` with
// the other arguments (for benchmark::Initialize).
std::string take_md_option(int argc, char** argv, std::vector<char*>& rest);
// benchmark::Initialize on `args` (take_md_option's rest), then every registered benchmark with a
// CollectingReporter, which is returned.
CollectingReporter run_benchmarks(std::vector<char*>& args);
// "surfsup_x_bench --flags" as typed, for the results file.
std::string command_line(int argc, char** argv);
// Machine facts for the results header: CPU model, cores, compiler, date (UTC).
std::string machine_summary();

}  // namespace surfsup::bench
