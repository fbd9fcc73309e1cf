# The output files: JSON Schemas (schemas/), the Python readers (python/rins_data), all on the real
# outputs of the tools for a short scenario, made once by the data_outputs fixture.
if(TARGET rins-emu AND TARGET rins)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/outputs)
  add_test(NAME data_outputs
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_outputs.py $<TARGET_FILE:rins-emu> $<TARGET_FILE:rins>
                   ${PROJECT_SOURCE_DIR} ${out})
  set_tests_properties(data_outputs PROPERTIES FIXTURES_SETUP data_outputs LABELS fast TIMEOUT 300)
  # The validator from Debian's python3-jsonschema (scripts/deps.sh): Debian's interpreter when present.
  find_program(RINS_DEBIAN_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(NOT RINS_DEBIAN_PYTHON3)
    set(RINS_DEBIAN_PYTHON3 python3)
  endif()
  add_test(NAME data_schemas
           COMMAND ${RINS_DEBIAN_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/schema_check.py ${PROJECT_SOURCE_DIR}/schemas ${out})
  add_test(NAME data_python_readers
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/rins_data_test.py ${PROJECT_SOURCE_DIR} ${out} -v)
  set_tests_properties(data_schemas data_python_readers PROPERTIES FIXTURES_REQUIRED data_outputs LABELS fast
                       TIMEOUT 60)
endif()
