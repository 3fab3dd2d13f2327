bdisp_add_test(test_stats
  SOURCES test_lag_products.cpp test_error_profile.cpp test_exponential_fit.cpp test_error_accumulator.cpp test_temporal_correlation.cpp
  LIBS bdisp::stats bdisp::model)
bdisp_add_test(test_stats_honesty SOURCES test_honesty.cpp LIBS bdisp::stats bdisp::model)
