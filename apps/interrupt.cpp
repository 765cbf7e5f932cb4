#include "apps/interrupt.h"

namespace surfsup::apps {
namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void surfsup_on_sigint(int) {
  g_interrupted.store(true);
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
}

}  // namespace

SigintScope::SigintScope() {
  g_interrupted.store(false);
  previous_ = std::signal(SIGINT, surfsup_on_sigint);
}

SigintScope::~SigintScope() { std::signal(SIGINT, previous_ == SIG_ERR ? SIG_DFL : previous_); }

const std::atomic<bool>* SigintScope::flag() const { return &g_interrupted; }

}  // namespace surfsup::apps
