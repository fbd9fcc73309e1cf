# Whole-chain fidelity (error budget) checks: emulator truth -> frames -> io front end -> nav.
# chain_budget_test runs the 2100 s Table 1 timeline several times: slow (Release only).
rins_add_gtest(chain_budget_test SOURCES chain_budget_test.cpp
               LIBS rins_emulator rins_io rins_nav LABELS slow TIMEOUT 900)
# Stage 4: the filter's measurement and force models against the truth formulas (links rins_calib).
rins_add_gtest(calib_model_test SOURCES calib_model_test.cpp
               LIBS rins_emulator rins_io rins_nav rins_calib LABELS slow TIMEOUT 600)
# Fast (ASan-friendly) short-timeline variant of stages 1-3.
rins_add_gtest(chain_short_test SOURCES chain_short_test.cpp LIBS rins_emulator rins_io rins_nav)
