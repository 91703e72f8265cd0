// The one list of model kinds (models::train::kClassifierKinds): every name gives its default
// parameters (DefaultModelSpec), and the classifier made from them reports that very name.
#include <gtest/gtest.h>

#include <string>

#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

TEST(ModelRegistry, EveryKindMakesAClassifierOfThatKind) {
  ASSERT_EQ(kClassifierKinds.size(), 9U);
  for (std::size_t i = 0; i < kClassifierKinds.size(); ++i) {
    const auto spec = DefaultModelSpec(kClassifierKinds[i]);
    ASSERT_TRUE(spec.has_value()) << kClassifierKinds[i];
    EXPECT_EQ(spec->index(), i) << kClassifierKinds[i];
    EXPECT_EQ(MakeClassifier(*spec)->Kind(), kClassifierKinds[i]);
  }
}

TEST(ModelRegistry, AnUnknownNameHasNoSpec) {
  EXPECT_FALSE(DefaultModelSpec("forest").has_value());
  EXPECT_FALSE(DefaultModelSpec("").has_value());
  EXPECT_FALSE(DefaultModelSpec("Random_Forest").has_value());
}

}  // namespace
}  // namespace underfoot::models::train
