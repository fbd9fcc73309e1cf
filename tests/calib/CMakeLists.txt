rins_add_gtest(calib_test SOURCES model_fd_test.cpp filter_linear_test.cpp robustness_test.cpp reference_attitude_test.cpp
               convergence_history_test.cpp size_effect_test.cpp residual_check_test.cpp
               LIBS rins_harness rins_calib rins_nav rins_emulator rins_io)
# rins-emu path-check: predicted sigmas = the filter's own (Table 2), an inner-axis-only path, the
# 15-minute path (~15 s CPU).
rins_add_gtest(calib_path_check_test SOURCES path_check_test.cpp
               LIBS rins_harness rins_calib rins_nav rins_emulator rins_io)
target_compile_definitions(calib_path_check_test PRIVATE RINS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Monte Carlo and end-to-end runs: Release CI pass only.
rins_add_gtest(calib_slow_test SOURCES filter_linear_mc_test.cpp end_to_end_test.cpp
               LIBS rins_harness rins_calib rins_nav rins_emulator rins_io LABELS slow TIMEOUT 900)
# rins-emu montecarlo reports what the individual calibrate runs give (errors against each run's
# truth.json, the biases at the end of the run), two seeds of the Table 2 scenario.
if(TARGET rins-emu)
  add_test(NAME calib_montecarlo_matches_calibrate
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/montecarlo_check.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_montecarlo_matches_calibrate PROPERTIES LABELS slow TIMEOUT 300)
  # montecarlo --shard K/N + --merge: statistics byte-identical to one unsharded run, the shards run
  # through GNU parallel (fast) and as a Slurm job array on a one-node cluster the test starts (slow).
  foreach(engine parallel slurm)
    add_test(NAME calib_montecarlo_shards_${engine}
             COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/montecarlo_shards.py ${engine} $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/tests/app/scenarios/calib-store-short.toml $d; rc=$?; rm -rf $d; exit $rc")
  endforeach()
  set_tests_properties(calib_montecarlo_shards_parallel PROPERTIES LABELS fast TIMEOUT 300)
  set_tests_properties(calib_montecarlo_shards_slurm PROPERTIES LABELS slow TIMEOUT 600)
  # The reference-attitude rule of a calibrated start, and gyro.scale.x / accel.scale.y consistent
  # with the Jacobians at the reference and at the strapdown attitude. ~2 min on 2 cores.
  add_test(NAME calib_reference_attitude_consistency
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/reference_attitude_check.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2-stable-bias.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_reference_attitude_consistency PROPERTIES LABELS slow TIMEOUT 600)
  # Priors far off (issue 5 must-show 5): +-1000 ppm scale factors and Kw 3.3 from a zero prior,
  # 2 passes, consistent and within the targets. ~15 s.
  add_test(NAME calib_far_prior_converges
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/far_prior_check.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_far_prior_converges PROPERTIES LABELS slow TIMEOUT 300)
  # One boot from nominal parameters, relinearised at half the path (docs/calibration-model.md
  # section 8, scenarios/paper-table2-one-boot.toml): consistent over seeds 1-10; without it (the
  # default) the nominal-start warning. ~40 s.
  add_test(NAME calib_one_boot_from_nominal
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/one_boot_check.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2-one-boot.toml ${PROJECT_SOURCE_DIR}/scenarios/paper-table2.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_one_boot_from_nominal PROPERTIES LABELS slow TIMEOUT 600)
  # The residual check (docs/calibration-model.md section 12) end to end on a shortened Table 2 path,
  # one boot: the swaying base rejected in every one of 3 seeds (assumption, period, stderr line); the
  # still base in none of 10 (~15 s CPU each).
  foreach(mode sway still)
    if(mode STREQUAL "sway")
      set(_seeds 3)
    else()
      set(_seeds 10)
    endif()
    add_test(NAME calib_residual_check_${mode}
             COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/residual_check_runs.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios $d ${mode} --seeds ${_seeds}; rc=$?; rm -rf $d; exit $rc")
    set_tests_properties(calib_residual_check_${mode} PROPERTIES LABELS slow TIMEOUT 300)
  endforeach()
  # A noisy 19-position three-axis-turntable log with accelerometers at their own points (1-6 cm),
  # model paper-size, 30 seeds, 2 boots (docs/calibration-results.md section 10): RMS(e/s) in
  # [0.6, 1.6] for the sensor parameters; conservative (at most 1.6, errors below 0.5 mm) for the
  # lever sums, the six size-effect parameters and Kw x/y (0.46-0.48 measured). ~4 min on 2 cores.
  add_test(NAME calib_turntable_size_consistency
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/turntable_size_mc.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/turntable-19pos-size.toml ${PROJECT_SOURCE_DIR}/scenarios/turntable-19pos-log.toml $d --seeds 30 --jobs 2 --upper-only lever.total,size.,accel.kw.x,accel.kw.y; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_turntable_size_consistency PROPERTIES LABELS "slow;long" TIMEOUT 2400)
  # Each accelerometer at its own point (Table 2 + 1-6 cm offsets), model paper-size, 30 seeds,
  # 2 boots: consistent (docs/calibration-results.md section 7). ~2 min on 2 quiet cores.
  add_test(NAME calib_size_effect_consistency
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/size_effect_consistency_check.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2-size.toml $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_size_effect_consistency PROPERTIES LABELS "slow;long" TIMEOUT 2400)
  # path-check's predicted sigmas against a 30-run Monte Carlo of Table 2 (2 boots). ~6 min on 2 cores.
  add_test(NAME calib_path_check_montecarlo
           COMMAND sh -c "d=$(mktemp -d) && python3 ${CMAKE_CURRENT_SOURCE_DIR}/path_check_mc.py $<TARGET_FILE:rins-emu> ${PROJECT_SOURCE_DIR}/scenarios/paper-table2.toml 30 $d; rc=$?; rm -rf $d; exit $rc")
  set_tests_properties(calib_path_check_montecarlo PROPERTIES LABELS "slow;long" TIMEOUT 1800)
endif()
