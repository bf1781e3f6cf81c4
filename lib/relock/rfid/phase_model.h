#pragma once

#include <cmath>

namespace relock::rfid {

constexpr double kSpeedOfLight = 299792458.0;  // m/s

/// Carrier wavelength in metres.
inline double wavelength(double freq_hz) { return kSpeedOfLight / freq_hz; }

/// Radians of round-trip phase per metre of reader-tag distance (the
/// phase models' k in phase = k d + offset).
inline double round_trip_wavenumber(double freq_hz) { return 4.0 * M_PI / wavelength(freq_hz); }

/// The backscatter phase of a reader-tag distance: the carrier travels there
/// and back, hence 4*pi rather than 2*pi per wavelength.
inline double round_trip_phase(double distance, double freq_hz) {
  return 4.0 * M_PI * distance / wavelength(freq_hz);
}

/// An angle wrapped to [0, 2*pi), the reader's convention.
inline double wrap_phase(double phi) {
  phi = std::fmod(phi, 2.0 * M_PI);
  if (phi < 0) phi += 2.0 * M_PI;
  return phi >= 2.0 * M_PI ? 0.0 : phi;
}

}  // namespace relock::rfid
