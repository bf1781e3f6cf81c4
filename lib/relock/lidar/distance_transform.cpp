#include "relock/lidar/distance_transform.h"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <vector>

namespace relock::lidar {

namespace {

// d[q] = min_p f[p] + (q - p)^2 over the n samples of f. v, z: scratch of
// n and n + 1 entries.
void transform_line(const float* f, float* d, int n, std::vector<int>& v, std::vector<double>& z) {
  if (n == 0) return;
  int k = 0;  // index of the rightmost parabola of the envelope
  v[0] = 0;
  z[0] = -std::numeric_limits<double>::infinity();
  z[1] = std::numeric_limits<double>::infinity();
  // Where the parabola from q crosses the one from p.
  const auto cross = [&](int q, int p) {
    return ((double(f[q]) + double(q) * q) - (double(f[p]) + double(p) * p)) / (2.0 * (q - p));
  };
  for (int q = 1; q < n; ++q) {
    double s = cross(q, v[k]);
    while (s <= z[k]) s = cross(q, v[--k]);  // q's parabola hides v[k]'s; never past z[0] = -inf
    ++k;
    v[k] = q;
    z[k] = s;
    z[k + 1] = std::numeric_limits<double>::infinity();
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < q) ++j;
    const int p = v[j];
    d[q] = static_cast<float>(double(q - p) * (q - p) + f[p]);
  }
}

}  // namespace

void squared_distance_transform(int size_x, int size_y, const std::function<void(int, std::uint8_t*)>& mark_row,
                                const std::function<void(int, const float*)>& take_row) {
  if (size_x < 0 || size_y < 0) throw std::invalid_argument("squared_distance_transform: negative size");
  const std::size_t sx = static_cast<std::size_t>(size_x);
  constexpr std::uint8_t kFar = 255;  // 255 cells or more along the column, or none
  // Along the columns: the distance to the nearest marked cell of the
  // column, by a sweep up and one down, row by row (contiguous in memory).
  std::vector<std::uint8_t> column(sx * static_cast<std::size_t>(size_y));
  std::vector<std::uint8_t> marks(sx);
  for (int y = 0; y < size_y; ++y) {
    mark_row(y, marks.data());
    std::uint8_t* row = &column[y * sx];
    const std::uint8_t* below = y > 0 ? &column[(y - 1) * sx] : nullptr;
    for (std::size_t x = 0; x < sx; ++x)
      row[x] = marks[x] ? 0 : (below && below[x] < kFar ? static_cast<std::uint8_t>(below[x] + 1) : kFar);
  }
  for (int y = size_y - 2; y >= 0; --y) {
    std::uint8_t* row = &column[y * sx];
    const std::uint8_t* above = &column[(y + 1) * sx];
    for (std::size_t x = 0; x < sx; ++x)
      if (above[x] < kFar && above[x] + 1 < row[x]) row[x] = static_cast<std::uint8_t>(above[x] + 1);
  }
  // Along each row: the lower envelope of the column distances' parabolas.
  // A far column counts as exactly 255 cells: never more than the truth.
  std::vector<float> f(sx), d(sx);
  std::vector<int> v(sx);
  std::vector<double> z(sx + 1);
  for (int y = 0; y < size_y; ++y) {
    const std::uint8_t* row = &column[y * sx];
    for (std::size_t x = 0; x < sx; ++x) f[x] = float(row[x]) * float(row[x]);
    transform_line(f.data(), d.data(), size_x, v, z);
    take_row(y, d.data());
  }
}

}  // namespace relock::lidar
