#include "coreg/jobs/messages.hpp"

#ifndef COREG_VERSION
#define COREG_VERSION "unknown"
#endif

namespace coreg {

std::string name_settings(std::string message, const std::map<std::string, std::string>& names) {
  for (const auto& [key, name] : names) {
    const std::string token = "{" + key + "}";
    for (std::size_t at = message.find(token); at != std::string::npos;
         at = message.find(token, at + name.size()))
      message.replace(at, token.size(), name);
  }
  return message;
}

const char* coreg_version() {
  return COREG_VERSION;
}

}  // namespace coreg
