#pragma once
// Ctrl-C for long commands (design, landscape): while a SigintScope lives, the first SIGINT sets
// the flag (the work stops at its next check and writes its outputs), a second one ends the
// process at once. The previous handler is restored when the scope ends. One scope at a time.
#include <atomic>
#include <csignal>

namespace surfsup::apps {

class SigintScope {
 public:
  SigintScope();
  ~SigintScope();
  SigintScope(const SigintScope&) = delete;
  SigintScope& operator=(const SigintScope&) = delete;

  const std::atomic<bool>* flag() const;  // set by the first SIGINT
  bool interrupted() const { return flag()->load(); }

 private:
  void (*previous_)(int) = SIG_DFL;
};

}  // namespace surfsup::apps
