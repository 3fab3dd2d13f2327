bdisp_add_test(test_pipeline SOURCES test_ingest_run.cpp LIBS bdisp::pipeline)
