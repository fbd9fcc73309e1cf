// 1 h of pulse accounting (14.4 million samples at 4 kHz) with counter wrap-around, random dropped
// and repeated frames: zero pulses lost (slow label: Release CI pass only).
#include <gtest/gtest.h>

#include "chain.h"

TEST(PulseAccountingSlow, OneHourAt24BitsZeroLost) { rins::test::run_accounting(3600.0, 24, 1500.0); }
