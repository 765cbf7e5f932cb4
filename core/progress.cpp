#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

#include <fmt/format.h>

#include "core/cluster.h"

namespace surfsup {
namespace {
std::string format_seconds(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  int t = static_cast<int>(s + 0.5);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}
}  // namespace

Progress::Progress(std::string label, std::int64_t total, double log_every_s)
    : label_(std::move(label)), total_(total), log_every_s_(log_every_s), tty_(::isatty(2) != 0),
      start_(std::chrono::steady_clock::now()), last_print_(start_) {}

Progress::~Progress() {
  if (!finished_ && tty_ && done_ > 0) std::fputc('\n', stderr);
}

void Progress::update(std::int64_t done, const std::string& extra) {
  done_ = done;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_print_).count();
  if (since < (tty_ ? 0.2 : log_every_s_) && done < total_) return;
  last_print_ = now;
  print(false, extra);
}

void Progress::finish(const std::string& extra) {
  if (finished_) return;
  print(true, extra);
  finished_ = true;
}

void Progress::print(bool final_line, const std::string& extra) {
  if (!cluster::is_root()) return;  // under MPI, rank 0 reports (for its share of the work)
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double rate = elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0;
  double eta = rate > 0 ? static_cast<double>(total_ - done_) / rate : -1.0;
  std::string line = fmt::format("{}: {}/{} ({:.1f}%), {:.3g}/s, elapsed {}, eta {}{}{}", label_, done_, total_,
                                 total_ > 0 ? 100.0 * static_cast<double>(done_) / static_cast<double>(total_) : 100.0,
                                 rate, format_seconds(elapsed), final_line ? "0s" : format_seconds(eta),
                                 extra.empty() ? "" : ", ", extra);
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s%s", line.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace surfsup
