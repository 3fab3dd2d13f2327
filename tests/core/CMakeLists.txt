bdisp_add_test(test_core SOURCES test_datetime.cpp test_random.cpp test_exponential_process.cpp test_sorted_search.cpp LIBS bdisp::core)
