// Writes the code of every forest of forest_code_fixture.hpp (train::ForestCode) into one header, for
// forest_code_test (a build step of the tests).
#include <cstdio>
#include <fstream>

#include "models/forest_code_fixture.hpp"
#include "underfoot/models/train/forest_code.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT.hpp\n", argv[0]);
    return 2;
  }
  std::ofstream out(argv[1]);
  for (const auto& c : underfoot::models::forest_code_fixture::Cases())
    out << underfoot::models::train::ForestCode(c.model.View(), c.name) << "\n";
  return out ? 0 : 1;
}
