// Bad-input and fault tests (docs/robustness.md): toml.
#include <gtest/gtest.h>

#include "tests/test_util.h"

namespace caustica {
namespace {}  // namespace
}  // namespace caustica
