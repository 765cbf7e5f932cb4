#pragma once
// Progress: reports long work on stderr — a self-overwriting line with steps, rate and ETA when
// stderr is a terminal, plain log lines (at most one per `log_every_s` seconds) otherwise.
// Not thread-safe: call update() from one thread. Under MPI (core/cluster.h) only rank 0 prints.
#include <chrono>
#include <cstdint>
#include <string>

namespace surfsup {

class Progress {
 public:
  Progress(std::string label, std::int64_t total, double log_every_s = 5.0);
  ~Progress();  // finishes the line if it was not finished
  // Sets the number of steps done; `extra` is appended to the line (e.g. "loss 1.2e-3").
  void update(std::int64_t done, const std::string& extra = "");
  void finish(const std::string& extra = "");

 private:
  void print(bool final_line, const std::string& extra);
  std::string label_;
  std::int64_t total_;
  std::int64_t done_ = 0;
  double log_every_s_;
  bool tty_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_print_;
};

}  // namespace surfsup
