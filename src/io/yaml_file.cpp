#include "io/yaml_file.hpp"

#include <cctype>
#include <fstream>
#include <vector>

#include "util/input_file.hpp"
#include "pomona/error.hpp"

namespace pomona::io::detail {

constexpr std::uintmax_t kMaxYamlBytes = 4u << 20;

namespace {

// The YAML Pomona's readers accept, checked line by line before OpenCV parses it: OpenCV 4.6's
// parser loops forever or throws on malformed text (a NUL byte, a stray "---ML:1.", bytes
// outside ASCII: found by fuzz_board_yaml and fuzz_handeye_yaml). The subset is what OpenCV
// writes and what people type: "%YAML:1.0", "---", comments, "key: value", "- item", flow
// lists of scalars "[ 1, 2 ]" (over several lines too), "!!opencv-matrix" tags, "{}" and "[]".
class YamlSubset {
 public:
  YamlSubset(const std::string& path, const std::string& what) : path_(path), what_(what) {}

  void check(const std::string& text) {
    size_t start = 0;
    for (int n = 1; start < text.size(); ++n) {
      size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      std::string line = text.substr(start, end - start);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      checkLine(line, n);
      start = end + 1;
    }
    if (depth_ > 0) fail(0, "a '[' list is never closed");
  }

 private:
  [[noreturn]] void fail(int n, const std::string& why) const {
    throw Error(path_ + ": " + what_ + (n > 0 ? " line " + std::to_string(n) : std::string()) + ": " + why +
                " (expected OpenCV-style YAML: key: value lines)");
  }

  static bool keyChar(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  }
  static bool keyStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
  static bool scalarChar(char c) { return keyChar(c) || c == '+' || c == '/' || c == ' '; }

  // A quoted string from s[i] (a quote); returns the index after it.
  size_t quoted(const std::string& s, size_t i, int n) const {
    const char q = s[i];
    for (size_t k = i + 1; k < s.size(); ++k) {
      if (q == '"' && s[k] == '\\') {
        ++k;
        continue;
      }
      if (s[k] == q) return k + 1;
    }
    fail(n, "unterminated quoted string");
  }

  // Scalars, quoted strings and commas inside a flow list, up to and including ']'.
  size_t listItems(const std::string& s, size_t i, int n) {
    while (i < s.size()) {
      const char c = s[i];
      if (c == ']') {
        --depth_;
        return i + 1;
      }
      if (c == '"' || c == '\'')
        i = quoted(s, i, n);
      else if (c == ',' || scalarChar(c))
        ++i;
      else
        fail(n, std::string("unexpected '") + printable(c) + "' in a list");
    }
    return i;  // continues on the next line
  }

  static std::string printable(char c) {
    return std::isprint(static_cast<unsigned char>(c)) ? std::string(1, c)
                                                       : "\\x" + std::to_string(int(static_cast<unsigned char>(c)));
  }

  // What follows "key:" or "-": empty, a scalar, a quoted string, a tag, a list, "{}". True
  // when it opens a block on the following, deeper lines (nothing, or only a tag).
  bool value(const std::string& s, size_t i, int n) {
    while (i < s.size() && s[i] == ' ') ++i;
    if (i >= s.size() || s[i] == '#') return true;
    bool opens = false;
    if (s[i] == '"' || s[i] == '\'') {
      i = quoted(s, i, n);
    } else if (s.compare(i, 2, "!!") == 0) {
      i += 2;
      while (i < s.size() && keyChar(s[i])) ++i;
      opens = true;
    } else if (s[i] == '[') {
      ++depth_;
      i = listItems(s, i + 1, n);
    } else if (s.compare(i, 2, "{}") == 0) {
      i += 2;
    } else {
      while (i < s.size() && scalarChar(s[i])) ++i;
    }
    while (i < s.size() && s[i] == ' ') ++i;
    if (i < s.size() && s[i] != '#') fail(n, std::string("unexpected '") + printable(s[i]) + "' after the value");
    return opens;
  }

  void checkLine(const std::string& line, int n) {
    size_t i = 0;
    while (i < line.size() && line[i] == ' ') ++i;
    if (depth_ > 0) {  // inside a list opened on an earlier line
      size_t j = listItems(line, i, n);
      while (j < line.size() && line[j] == ' ') ++j;
      if (j < line.size() && line[j] != '#')
        fail(n, std::string("unexpected '") + printable(line[j]) + "' after the list");
      return;
    }
    if (i == line.size() || line[i] == '#') return;
    if (n == 1 && line.compare(0, 5, "%YAML") == 0) {
      if (line != "%YAML:1.0" && line != "%YAML 1.0" && line != "%YAML:1.2" && line != "%YAML 1.2")
        fail(n, "the first line must be %YAML:1.0");
      return;
    }
    if (i == 0 && (line == "---" || line == "...")) return;
    // A value on its own line, under the key above ("warnings:" then "   []").
    if (line[i] == '[' || line[i] == '{' || line[i] == '"' || line[i] == '\'') {
      if (!opened_ || (!blocks_.empty() && static_cast<int>(i) <= blocks_.back().indent))
        fail(n, "a value on its own line must follow a 'key:' and be indented under it");
      opened_ = false;
      value(line, i, n);
      return;
    }
    const bool item = line[i] == '-' && (i + 1 == line.size() || line[i + 1] == ' ');
    enter(static_cast<int>(i), item ? Kind::seq : Kind::map, n);
    if (item) {
      size_t k = i + 1;
      while (k < line.size() && line[k] == ' ') ++k;
      const bool has_key = line.find(": ", k) != std::string::npos || (!line.empty() && line.back() == ':');
      if (k < line.size() && has_key && line[k] != '"' && line[k] != '\'' && line[k] != '[') {
        enter(static_cast<int>(k), Kind::map, n, true);  // "- key: value": a map inside the item
        opened_ = value(line, key(line, k, n), n);
      } else {
        opened_ = value(line, k, n);
      }
      return;
    }
    opened_ = value(line, key(line, i, n), n);
  }

  // Block structure: every line at one indentation is of one kind (map keys or list items); a
  // deeper line must follow a line that opened a block. OpenCV's parser is not safe otherwise.
  enum class Kind { map, seq };
  struct Block {
    int indent;
    Kind kind;
  };
  void enter(int indent, Kind kind, int n, bool inside_item = false) {
    // A deeper line after one that opened a block starts that block; a line that is not deeper
    // leaves the opener's value empty (null), as YAML allows.
    if (inside_item || (opened_ && (blocks_.empty() || indent > blocks_.back().indent))) {
      blocks_.push_back({indent, kind});
      opened_ = false;
      return;
    }
    opened_ = false;
    while (!blocks_.empty() && blocks_.back().indent > indent) blocks_.pop_back();
    if (blocks_.empty()) {
      if (indent != 0 || kind != Kind::map) fail(n, "the document must start with 'key: value' at column 1");
      blocks_.push_back({indent, kind});
      return;
    }
    if (blocks_.back().indent != indent) fail(n, "indentation does not match any enclosing block");
    if (blocks_.back().kind != kind) fail(n, "list items and 'key: value' lines mixed at one indentation");
  }

  // "key:" from i; returns the index after the colon.
  size_t key(const std::string& s, size_t i, int n) const {
    const size_t start = i;
    if (i < s.size() && (s[i] == '"' || s[i] == '\''))
      i = quoted(s, i, n);
    else if (i < s.size() && keyStart(s[i]))
      while (i < s.size() && keyChar(s[i])) ++i;
    if (i == start || i >= s.size() || s[i] != ':' || (i + 1 < s.size() && s[i + 1] != ' '))
      fail(n, "expected 'key: value'");
    return i + 1;
  }

  const std::string& path_;
  const std::string& what_;
  int depth_ = 0;        // open '[' lists
  bool opened_ = false;  // the previous line opened a block
  std::vector<Block> blocks_;
};

}  // namespace

cv::FileStorage openYamlForReading(const std::string& path, const std::string& what) {
  const std::uintmax_t size = util::requireInputFile(path, what);
  // Text, and small: OpenCV's parser loops forever on an embedded NUL byte (found by
  // fuzz_handeye_yaml), and no calibration file is megabytes long.
  if (size > kMaxYamlBytes)
    throw Error(path + ": " + what + " is " + std::to_string(size) + " bytes; expected a small text file");
  {
    std::ifstream in(path, std::ios::binary);
    std::string text(static_cast<size_t>(size), '\0');
    if (!in.read(text.data(), static_cast<std::streamsize>(size))) throw Error(path + ": cannot read " + what);
    if (text.find('\0') != std::string::npos)
      throw Error(path + ": " + what + " contains a NUL byte (not a text file)");
    YamlSubset(path, what).check(text);
  }
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error(path + ": not a readable " + what + " (OpenCV YAML/XML: " + std::string(e.err) + ")");
  } catch (const std::exception& e) {  // OpenCV's parser also lets std::length_error through
    throw Error(path + ": not a readable " + what + " (OpenCV YAML/XML: " + std::string(e.what()) + ")");
  }
  if (!fs.isOpened()) throw Error(path + ": cannot open " + what + " as OpenCV YAML/XML");
  // Keys are looked up on the root: OpenCV asserts (throws past callers) when it is a list.
  if (!fs.root().isMap())
    throw Error(path + ": " + what + " must be a YAML mapping of keys (found a list or a scalar)");
  return fs;
}

cv::Mat readSmallMatrix(const cv::FileNode& node, const std::string& path, const std::string& key, int rows, int cols) {
  const std::string shape = std::to_string(rows) + "x" + std::to_string(cols);
  if (node.empty()) throw Error(path + ": missing '" + key + "' (a " + shape + " matrix)");
  if (!node.isMap() || !node["rows"].isInt() || !node["cols"].isInt() || static_cast<int>(node["rows"]) != rows ||
      static_cast<int>(node["cols"]) != cols || !node["data"].isSeq() ||
      static_cast<int>(node["data"].size()) != rows * cols)
    throw Error(path + ": '" + key + "' must be a " + shape + " !!opencv-matrix");
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception& e) {
    throw Error(path + ": '" + key + "' is not a readable matrix (" + e.err + ")");
  }
  if (m.rows != rows || m.cols != cols || m.channels() != 1)
    throw Error(path + ": '" + key + "' must be a " + shape + " matrix");
  m.convertTo(m, CV_64F);
  return m;
}

}  // namespace pomona::io::detail
