# The SQLite catalog: the only code that includes sqlite3.h.
add_library(bdisp_db
  database.cpp
  statement.cpp
  transaction.cpp
  schema.cpp
  content_hash.cpp
  catalog.cpp
  catalog_check.cpp
  ingest_run.cpp
  error_models.cpp
)
add_library(bdisp::db ALIAS bdisp_db)
target_link_libraries(bdisp_db PUBLIC bdisp::core PRIVATE SQLite::SQLite3)
target_link_libraries(bdisp_db PUBLIC Threads::Threads)
