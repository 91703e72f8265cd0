#pragma once
/// `underfoot simulate wheel_energy`, `train --setup wheel_energy` and `stream` with a wheel_energy
/// model (its handler: stream_service.hpp) (docs/wheel_energy_live.md); called from main.cpp.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

namespace underfoot::cli {

using ProgressFn = std::function<void(const std::string&, std::size_t, std::size_t)>;

int RunWheelEnergySimulate(const std::string& out, int trial, std::uint64_t seed);

}  // namespace underfoot::cli
