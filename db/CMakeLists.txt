# The SQLite catalog: the only code that includes sqlite3.h. Takes the profile vocabulary from
# bdisp::core, not from ingest.
add_library(bdisp_db
  database.cpp
  statement.cpp
  transaction.cpp
  schema.cpp
  content_hash.cpp
  catalog.cpp
  catalog_check.cpp
  value_sets.cpp
  error_models.cpp
)
add_library(bdisp::db ALIAS bdisp_db)
bdisp_folder_headers(bdisp_db db)
target_link_libraries(bdisp_db PUBLIC bdisp::core PRIVATE SQLite::SQLite3)
