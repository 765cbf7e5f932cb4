#include "design/optimizer.h"

#include "core/error.h"

namespace surfsup::design {

const char* to_string(OptimizeStatus s) {
  switch (s) {
    case OptimizeStatus::kConverged: return "converged";
    case OptimizeStatus::kStopped: return "stopped";
    case OptimizeStatus::kAborted: return "aborted";
    case OptimizeStatus::kFailed: return "failed";
  }
  return "?";
}

OptimizeResult result_from_exception(const std::exception_ptr& e, const Eigen::VectorXd& x) {
  OptimizeResult out;
  out.x_final = x;
  try {
    std::rethrow_exception(e);
  } catch (const StopRequested& s) {
    out.status = OptimizeStatus::kStopped;
    out.message = s.what();
  } catch (const EvaluationAborted& a) {
    out.status = OptimizeStatus::kAborted;
    out.message = a.what();
  } catch (const std::exception& other) {
    out.status = OptimizeStatus::kFailed;
    out.message = std::string("exception in a callback: ") + other.what();
  } catch (...) {
    out.status = OptimizeStatus::kFailed;
    out.message = "unknown exception in a callback";
  }
  return out;
}

}  // namespace surfsup::design
