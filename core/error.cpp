#include "core/error.h"

namespace surfsup {

void rethrow_with_context(const std::string& where, const std::exception& e) {
  throw Error(where + ": " + e.what());
}

}  // namespace surfsup
