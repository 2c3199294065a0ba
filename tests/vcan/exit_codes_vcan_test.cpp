// The cells of the README's exit-code table that need an interface (tests/support/exit_code_cases.hpp,
// `vcan` cases): run against the built `anglegw` on vcan0, while a background cansend keeps
// frames coming for `monitor --count`.

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "exit_code_cases.hpp"
#include "exit_code_walker.hpp"
#include "vcan_support.hpp"

namespace anglegw::test {
namespace {

class ExitCodesVcan : public VcanTest {
 protected:
  static void SetUpTestSuite() { files_ = std::make_unique<ExitCodeFiles>(); }
  static void TearDownTestSuite() { files_.reset(); }
  static std::unique_ptr<ExitCodeFiles> files_;
};
std::unique_ptr<ExitCodeFiles> ExitCodesVcan::files_;

TEST_F(ExitCodesVcan, EveryInterfaceCellOfTheReadmeTable) {
  if (HasFatalFailure()) return;
  ASSERT_TRUE(files_->ready()) << files_->problem();
  ASSERT_EQ(shell("command -v cansend > /dev/null"), 0) << "cansend (can-utils) not found";
  std::size_t ran = 0;
  for (std::size_t i = 0; i < exit_code_cases().size(); ++i) {
    const ExitCodeCase& c = exit_code_cases()[i];
    if (!c.vcan) continue;
    SCOPED_TRACE(case_name(i));
    // Frames on vcan0 for the next few seconds (monitor --count waits for one).
    const std::string sender = "(for n in $(seq 1 40); do cansend vcan0 123#0011 2>/dev/null; sleep 0.1; done) & ";
    expect_exit_code(c, *files_, i, sender);
    ++ran;
  }
  EXPECT_GE(ran, 3u);
}

}  // namespace
}  // namespace anglegw::test
