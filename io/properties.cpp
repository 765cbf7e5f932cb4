#include "io/properties.h"

#include <cstdint>

#include "core/error.h"

namespace surfsup::io {
namespace {

void append_utf8(std::string& out, std::uint32_t c) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\f'; }

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// A logical line with its continuations joined (escapes still in place), and where it started.
struct LogicalLine {
  std::string text;
  int line = 0;
};

// Decodes escapes of s[begin, end) into UTF-8.
std::string unescape(const std::string& s, std::size_t begin, std::size_t end, const std::string& where, int line) {
  std::string out;
  for (std::size_t i = begin; i < end; ++i) {
    const char c = s[i];
    if (c != '\\' || i + 1 >= end) {
      append_utf8(out, static_cast<unsigned char>(c));  // ISO 8859-1: byte = code point
      continue;
    }
    const char e = s[++i];
    switch (e) {
      case 't': out += '\t'; break;
      case 'n': out += '\n'; break;
      case 'r': out += '\r'; break;
      case 'f': out += '\f'; break;
      case 'u': {
        std::uint32_t code = 0;
        for (int k = 0; k < 4; ++k) {
          const int h = i + 1 + static_cast<std::size_t>(k) < end ? hex_value(s[i + 1 + static_cast<std::size_t>(k)]) : -1;
          if (h < 0) fail("{}:{}: malformed \\u escape (expected 4 hex digits)", where, line);
          code = code * 16 + static_cast<std::uint32_t>(h);
        }
        i += 4;
        append_utf8(out, code);
        break;
      }
      default: append_utf8(out, static_cast<unsigned char>(e));
    }
  }
  return out;
}

}  // namespace

std::map<std::string, std::string> parse_properties(std::string_view text, const std::string& where) {
  std::map<std::string, std::string> out;
  std::size_t pos = 0;
  int line_number = 0;
  while (pos < text.size()) {
    LogicalLine logical;
    bool continued = true, first = true;
    while (continued && pos <= text.size()) {
      std::size_t eol = text.find_first_of("\r\n", pos);
      if (eol == std::string_view::npos) eol = text.size();
      std::string_view physical = text.substr(pos, eol - pos);
      ++line_number;
      if (first) logical.line = line_number;
      pos = eol;
      if (pos < text.size() && text[pos] == '\r') ++pos;
      if (pos < text.size() && text[pos] == '\n') ++pos;
      std::size_t skip = 0;
      while (skip < physical.size() && is_space(physical[skip])) ++skip;
      physical.remove_prefix(skip);
      if (first && (physical.empty() || physical[0] == '#' || physical[0] == '!')) break;  // blank or comment
      first = false;
      std::size_t slashes = 0;
      while (slashes < physical.size() && physical[physical.size() - 1 - slashes] == '\\') ++slashes;
      continued = slashes % 2 == 1;
      if (continued) physical.remove_suffix(1);
      logical.text.append(physical);
      if (pos >= text.size()) break;
    }
    const std::string& s = logical.text;
    if (s.empty()) continue;
    // The key ends at the first unescaped separator.
    std::size_t k = 0;
    while (k < s.size() && s[k] != '=' && s[k] != ':' && !is_space(s[k])) k += s[k] == '\\' ? 2 : 1;
    k = std::min(k, s.size());
    std::size_t v = k;
    while (v < s.size() && is_space(s[v])) ++v;
    if (v < s.size() && (s[v] == '=' || s[v] == ':')) ++v;
    while (v < s.size() && is_space(s[v])) ++v;
    out[unescape(s, 0, k, where, logical.line)] = unescape(s, v, s.size(), where, logical.line);
  }
  return out;
}

}  // namespace surfsup::io
