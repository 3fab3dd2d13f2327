#pragma once
// The error hierarchy of bdisp. Libraries throw; only main() catches and maps each type to an
// exit code: UsageError -> 2, every other Error -> 1.

#include <stdexcept>
#include <string>

namespace bdisp {

/// Base of every error bdisp throws on purpose. The message is one sentence naming the file,
/// flag or field at fault and the value.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Bad command-line usage: unknown flag, value out of range, conflicting options (exit 2).
class UsageError : public Error {
public:
    using Error::Error;
};

/// Input data that cannot be used: a malformed file, a missing field, an impossible value (exit 1).
class DataError : public Error {
public:
    using Error::Error;
};

/// An ecCodes failure, with the ecCodes return code, the file, the 1-based message number
/// (0 when not known) and the key involved (empty when none).
class GribError : public DataError {
public:
    GribError(const std::string& what, int rc, std::string file, long message_index, std::string key)
        : DataError(what), m_rc(rc), m_file(std::move(file)), m_message_index(message_index), m_key(std::move(key)) {}
    int rc() const noexcept { return m_rc; }
    const std::string& file() const noexcept { return m_file; }
    long message_index() const noexcept { return m_message_index; }
    const std::string& key() const noexcept { return m_key; }

private:
    int m_rc;
    std::string m_file;
    long m_message_index;
    std::string m_key;
};

/// A SQLite failure, with the extended result code and the statement that failed.
class DbError : public Error {
public:
    DbError(const std::string& what, int extended_rc, std::string sql)
        : Error(what), m_extended_rc(extended_rc), m_sql(std::move(sql)) {}
    int extended_rc() const noexcept { return m_extended_rc; }
    const std::string& sql() const noexcept { return m_sql; }

private:
    int m_extended_rc;
    std::string m_sql;
};

}  // namespace bdisp
