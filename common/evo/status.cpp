#include "evo/status.hpp"

#include <cstdio>

namespace evo {

const char* status_code_name(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "OK";
    case StatusCode::kInvalidArgument:
      return "INVALID_ARGUMENT";
    case StatusCode::kNotFound:
      return "NOT_FOUND";
    case StatusCode::kFailedPrecondition:
      return "FAILED_PRECONDITION";
    case StatusCode::kResourceExhausted:
      return "RESOURCE_EXHAUSTED";
    case StatusCode::kUnavailable:
      return "UNAVAILABLE";
    case StatusCode::kInternal:
      return "INTERNAL";
  }
  return "UNKNOWN";
}

namespace {

// bytes of the control character at text[i], or 0 when there is none
std::size_t control_character_at(std::string_view text, std::size_t i) {
  const auto c = static_cast<unsigned char>(text[i]);
  if (c < 0x20 || c == 0x7f) return 1;
  if (c == 0xc2 && i + 1 < text.size()) {
    const auto next = static_cast<unsigned char>(text[i + 1]);
    if (next >= 0x80 && next <= 0x9f) return 2;
  }
  return 0;
}

}  // namespace

std::size_t find_control_character(std::string_view text) {
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (control_character_at(text, i) > 0) return i;
  }
  return std::string_view::npos;
}

std::string escape_control_characters(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const std::size_t n = control_character_at(text, i);
    if (n == 0) {
      out += text[i];
      continue;
    }
    const auto c = static_cast<unsigned char>(text[i]);
    char escape[8];
    if (n == 2) {
      std::snprintf(escape, sizeof escape, "\\u%04x", static_cast<unsigned char>(text[i + 1]));
      ++i;
    } else if (c == '\n' || c == '\t' || c == '\r') {
      std::snprintf(escape, sizeof escape, "\\%c", c == '\n' ? 'n' : c == '\t' ? 't' : 'r');
    } else {
      std::snprintf(escape, sizeof escape, "\\x%02x", c);
    }
    out += escape;
  }
  return out;
}

std::string quoted(std::string_view value) {
  // built by appending (GCC 12 warns falsely about "\"" + std::string)
  std::string out = "\"";
  out += escape_control_characters(value.substr(0, kMaxQuotedBytes));
  if (value.size() <= kMaxQuotedBytes) return out += "\"";
  return out.append("...\" (").append(std::to_string(value.size())).append(" bytes)");
}

}  // namespace evo
