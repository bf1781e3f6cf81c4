#pragma once

#include <cstdint>
#include <functional>

namespace relock::lidar {

/// Column distances are held in bytes: squared distances below this are
/// exact, larger ones are at least this (and at most the true value).
constexpr float kExactDistanceSquaredCells = 255.0f * 255.0f;

/// The squared Euclidean distance, in cells², from the centre of each cell
/// of a `size_x` x `size_y` grid to the centre of the nearest marked cell,
/// row by row: `mark_row(y, marks)` fills row y's size_x marks (non-zero:
/// marked), `take_row(y, d_sq)` receives its size_x distances. Exact below
/// kExactDistanceSquaredCells, a lower bound of at least that beyond (also
/// where nothing is marked). O(cells) in time, one byte per cell in memory:
/// the distance along each column by a sweep down and one up, then along
/// each row Felzenszwalb and Huttenlocher's lower envelope of parabolas
/// ("Distance transforms of sampled functions", Theory of Computing 8, 2012).
void squared_distance_transform(int size_x, int size_y, const std::function<void(int, std::uint8_t*)>& mark_row,
                                const std::function<void(int, const float*)>& take_row);

}  // namespace relock::lidar
