#pragma once

#include <cctype>
#include <cstdlib>
#include <string>
#include <vector>

// Well-formedness checks for the SVG tests: a small checker of our own (the
// project has no XML library) and, where python3 exists, its real parser.
namespace rgbd::test {

// Empty when text is well-formed XML as far as the plot writer's output can
// go: one root, balanced and properly nested tags, quoted attributes, only
// the five predefined or numeric entities, no raw '<' or '&' in text.
inline std::string xml_problem(const std::string& text) {
  std::vector<std::string> open;
  size_t roots = 0;
  size_t i = 0;
  const auto is_name = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' ||
           c == '.';
  };
  const auto check_entities = [](const std::string& s) -> std::string {
    for (size_t k = s.find('&'); k != std::string::npos; k = s.find('&', k + 1)) {
      const size_t end = s.find(';', k);
      if (end == std::string::npos) return "unterminated entity";
      const std::string name = s.substr(k + 1, end - k - 1);
      if (name != "amp" && name != "lt" && name != "gt" && name != "quot" && name != "apos" &&
          (name.empty() || name[0] != '#'))
        return "unknown entity &" + name + ";";
    }
    return {};
  };
  while (i < text.size()) {
    const size_t lt = text.find('<', i);
    const std::string between =
        text.substr(i, lt == std::string::npos ? std::string::npos : lt - i);
    if (between.find('>') != std::string::npos) return "raw '>' outside a tag";
    if (auto e = check_entities(between); !e.empty()) return e;
    if (open.empty() && between.find_first_not_of(" \t\r\n") != std::string::npos)
      return "text outside the root element";
    if (lt == std::string::npos) break;
    if (text.compare(lt, 5, "<?xml") == 0) {
      if (lt != 0) return "XML declaration not at the start";
      const size_t end = text.find("?>", lt);
      if (end == std::string::npos) return "unterminated declaration";
      i = end + 2;
      continue;
    }
    if (text.compare(lt, 4, "<!--") == 0) {
      const size_t end = text.find("-->", lt);
      if (end == std::string::npos) return "unterminated comment";
      i = end + 3;
      continue;
    }
    size_t k = lt + 1;
    const bool closing = k < text.size() && text[k] == '/';
    if (closing) ++k;
    const size_t name_start = k;
    while (k < text.size() && is_name(text[k])) ++k;
    const std::string name = text.substr(name_start, k - name_start);
    if (name.empty()) return "tag without a name at offset " + std::to_string(lt);
    if (closing) {
      while (k < text.size() && std::isspace(static_cast<unsigned char>(text[k]))) ++k;
      if (k >= text.size() || text[k] != '>') return "malformed end tag </" + name;
      if (open.empty() || open.back() != name) return "unbalanced </" + name + ">";
      open.pop_back();
      i = k + 1;
      continue;
    }
    // Attributes: name="value" or name='value', each name once.
    std::vector<std::string> names;
    bool self_closing = false;
    for (;;) {
      while (k < text.size() && std::isspace(static_cast<unsigned char>(text[k]))) ++k;
      if (k >= text.size()) return "unterminated tag <" + name;
      if (text[k] == '>') break;
      if (text.compare(k, 2, "/>") == 0) {
        self_closing = true;
        ++k;
        break;
      }
      const size_t a = k;
      while (k < text.size() && is_name(text[k])) ++k;
      if (a == k) return "bad attribute in <" + name;
      const std::string attribute = text.substr(a, k - a);
      for (const auto& n : names)
        if (n == attribute) return "duplicate attribute " + attribute;
      names.push_back(attribute);
      if (k >= text.size() || text[k] != '=') return "attribute without value in <" + name;
      ++k;
      if (k >= text.size() || (text[k] != '"' && text[k] != '\'')) return "unquoted attribute";
      const char quote = text[k];
      const size_t end = text.find(quote, k + 1);
      if (end == std::string::npos) return "unterminated attribute value";
      const std::string value = text.substr(k + 1, end - k - 1);
      if (value.find('<') != std::string::npos) return "'<' in an attribute value";
      if (auto e = check_entities(value); !e.empty()) return e;
      k = end + 1;
    }
    if (open.empty()) {
      if (++roots > 1) return "more than one root element";
    }
    if (!self_closing) open.push_back(name);
    i = k + 1;
  }
  if (!open.empty()) return "unclosed <" + open.back() + ">";
  if (roots != 1) return "no root element";
  return {};
}

// Result of python3's xml.dom.minidom on every path: 0 all parsed, 1 one
// failed, -1 when python3 is not available (callers skip). One interpreter
// for all files, since starting python dominates the test's time.
inline int python_xml_parse(const std::vector<std::string>& paths) {
  static const bool available =
      std::system("python3 -c 'import xml.dom.minidom' >/dev/null 2>&1") == 0;
  if (!available) return -1;
  std::string command =
      "python3 -c 'import sys, xml.dom.minidom\nfor p in sys.argv[1:]: xml.dom.minidom.parse(p)'";
  for (const std::string& path : paths) command += " '" + path + "'";
  command += " >/dev/null 2>&1";
  return std::system(command.c_str()) == 0 ? 0 : 1;
}

}  // namespace rgbd::test
