#include "coreg/core/warnings.hpp"

#include <iostream>
#include <mutex>

namespace coreg {
namespace {

std::mutex g_mutex;
WarningSink& sink() {
  static WarningSink s;
  return s;
}

}  // namespace

void warn(const std::string& message) {
  const std::lock_guard<std::mutex> lock(g_mutex);
  if (sink())
    sink()(message);
  else
    std::cerr << "warning: " << message << "\n";
}

WarningSink set_warning_sink(WarningSink s) {
  const std::lock_guard<std::mutex> lock(g_mutex);
  WarningSink old = std::move(sink());
  sink() = std::move(s);
  return old;
}

}  // namespace coreg
