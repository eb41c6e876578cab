#include "calib/target/point_file.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace ptzcal::calib {

Result<std::vector<Eigen::Vector2d>> ParsePointPairs(std::string_view text, std::string_view name) {
  std::vector<Eigen::Vector2d> points;
  auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; };
  const std::string where(name);
  size_t line_start = 0;
  int line_no = 0;
  while (line_start <= text.size()) {
    size_t line_end = text.find('\n', line_start);
    if (line_end == std::string_view::npos) line_end = text.size();
    const std::string_view line = text.substr(line_start, line_end - line_start);
    ++line_no;
    std::vector<double> values;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && is_space(line[i])) ++i;
      if (i >= line.size()) break;
      size_t j = i;
      while (j < line.size() && !is_space(line[j])) ++j;
      const std::string_view token = line.substr(i, j - i);
      double v = 0.0;
      // from_chars rejects a leading '+'; accept it as the C library would.
      const char* b = token.data() + (token.front() == '+' ? 1 : 0);
      const char* e = token.data() + token.size();
      auto [p, ec] = std::from_chars(b, e, v);
      if (ec != std::errc() || p != e || b == e)
        return MakeError(Errc::kParse, where + ":" + std::to_string(line_no) + ": '" +
                                           std::string(token) + "' is not a number");
      if (!std::isfinite(v))
        return MakeError(Errc::kParse, where + ":" + std::to_string(line_no) + ": '" +
                                           std::string(token) + "' is not a finite number");
      values.push_back(v);
      i = j;
    }
    if (values.size() % 2 != 0)
      return MakeError(Errc::kParse, where + ":" + std::to_string(line_no) + ": " +
                                         std::to_string(values.size()) +
                                         " values, but every point is an (x, y) pair");
    for (size_t k = 0; k < values.size(); k += 2) points.emplace_back(values[k], values[k + 1]);
    if (line_end == text.size()) break;
    line_start = line_end + 1;
  }
  if (points.empty()) return MakeError(Errc::kParse, where + ": no points in the file");
  return points;
}

Result<std::vector<Eigen::Vector2d>> ReadPointPairsFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return MakeError(Errc::kIo, path + ": cannot open: " + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return MakeError(Errc::kIo, path + ": read failed");
  return ParsePointPairs(buffer.str(), path);
}

}  // namespace ptzcal::calib
