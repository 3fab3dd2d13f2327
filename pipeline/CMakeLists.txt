# Orchestration of the catalog: the worker-thread ingest of many files (stat, hash, skip, decode on
# threads, one writer). The catalog itself (bdisp::db) stores one decoded file per transaction.
add_library(bdisp_pipeline ingest_run.cpp)
add_library(bdisp::pipeline ALIAS bdisp_pipeline)
bdisp_folder_headers(bdisp_pipeline pipeline)
target_link_libraries(bdisp_pipeline PUBLIC bdisp::db Threads::Threads)
