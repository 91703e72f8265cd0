// ParallelFor (eval/parallel.hpp): every item once, progress serialised and counting up, and
// the first exception - of an item or of the progress callback - rethrown to the caller instead of
// terminating the process.
#include "underfoot/eval/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <stdexcept>
#include <vector>

namespace underfoot::eval {
namespace {

TEST(ParallelFor, RunsEveryItemOnceAndReportsProgressInOrder) {
  for (const std::size_t threads : {1U, 2U, 4U}) {
    std::vector<std::atomic<int>> seen(100);
    std::vector<std::size_t> reported;
    ParallelFor(
        seen.size(), threads, [&](std::size_t i) { ++seen[i]; },
        [&](std::size_t done, std::size_t total) {
          EXPECT_EQ(total, seen.size());
          reported.push_back(done);
        });
    for (std::size_t i = 0; i < seen.size(); ++i)
      EXPECT_EQ(seen[i].load(), 1) << "item " << i << ", " << threads << " threads";
    ASSERT_EQ(reported.size(), seen.size()) << threads << " threads";
    for (std::size_t k = 0; k < reported.size(); ++k) EXPECT_EQ(reported[k], k + 1);  // serialised under one lock
  }
}

TEST(ParallelFor, AnItemsExceptionIsRethrownAndStopsTheHandOut) {
  for (const std::size_t threads : {1U, 2U}) {
    std::atomic<std::size_t> ran{0};
    try {
      ParallelFor(1000, threads, [&](std::size_t i) {
        ++ran;
        if (i == 3) throw std::invalid_argument("item 3 is bad");
      });
      FAIL() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_STREQ(e.what(), "item 3 is bad");
    }
    if (threads == 1) {
      EXPECT_EQ(ran.load(), 4U) << "the hand-out went on after the failure";
    }
  }
}

TEST(ParallelFor, AThrowingProgressCallbackIsRethrownNotTerminate) {
  for (const std::size_t threads : {1U, 2U}) {
    std::atomic<std::size_t> ran{0};
    std::size_t calls = 0;
    try {
      ParallelFor(
          1000, threads, [&](std::size_t) { ++ran; },
          [&](std::size_t done, std::size_t) {
            ++calls;
            if (done == 5) throw std::runtime_error("progress display closed");
          });
      FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "progress display closed");
    }
    EXPECT_EQ(calls, 5U) << threads << " threads: progress was called again after it threw";
    if (threads == 1) {
      EXPECT_EQ(ran.load(), 5U) << "the hand-out went on after the failure";
    }
  }
}

}  // namespace
}  // namespace underfoot::eval
