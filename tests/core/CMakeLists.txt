bdisp_add_test(test_core SOURCES test_datetime.cpp test_random.cpp test_exponential_process.cpp test_sorted_search.cpp test_cube_root.cpp LIBS bdisp::core)
