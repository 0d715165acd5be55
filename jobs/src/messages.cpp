#include "coreg/jobs/messages.hpp"

#ifndef COREG_VERSION
#define COREG_VERSION "unknown"
#endif

namespace coreg {

const char* coreg_version() {
  return COREG_VERSION;
}

}  // namespace coreg
