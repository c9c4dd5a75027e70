// Catch2's runner with one change: a run in which a test skipped for a missing reference tool
// (tests/common/reference_tools.h, only with MOTION_ALLOW_SKIP=1) exits with 77, CTest's
// SKIP_RETURN_CODE, unless something failed. A failing run never exits with 77.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "common/reference_tools.h"

bool& motion::test::any_skipped() {
  static bool skipped = false;
  return skipped;
}

int main(int argc, char* argv[]) {
  const int failed = Catch::Session().run(argc, argv);
  if (failed != 0) return failed == 77 ? 1 : failed;
  return motion::test::any_skipped() ? 77 : 0;
}
