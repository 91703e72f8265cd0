#pragma once
/// `underfoot simulate wheel_energy`, `train --setup wheel_energy` and `stream` with a wheel_energy
/// model (docs/wheel_energy_live.md); called from main.cpp.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

namespace underfoot::cli {

using ProgressFn = std::function<void(const std::string&, std::size_t, std::size_t)>;

int RunWheelEnergySimulate(const std::string& out, int trial, std::uint64_t seed);
/// memory_a <= 0: the default (0.1).
int RunWheelEnergyTrain(const std::string& out, bool quick, double memory_a, std::uint64_t seed, const ProgressFn& progress);
/// surface_db: "" for none; else loaded if it exists and saved (atomically) after every identification.
int RunWheelEnergyStream(const std::string& model_path, const std::string& input, const std::string& surface_db, bool quiet);

}  // namespace underfoot::cli
