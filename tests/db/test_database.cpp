// The RAII layer and the catalog's schema on real SQLite files in a temporary folder.

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/database.hpp"
#include "db/schema.hpp"
#include "db/statement.hpp"
#include "db/transaction.hpp"
#include "tests/db/temp_dir.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <set>

using namespace bdisp;
using namespace bdisp::db;
using bdisp::test::TempDir;

namespace {

std::string error_of(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const DbError& e) {
        return e.what();
    }
    return "(no DbError)";
}

std::set<std::string> tables(Database& db) {
    std::set<std::string> out;
    Statement st(db, "SELECT name FROM sqlite_master WHERE type = 'table'");
    while (st.step()) out.insert(st.column_text(0));
    return out;
}

}  // namespace

TEST(Database, FailedOpenNamesTheFileAndLeaksNothing) {
    TempDir dir;
    const auto path = dir / "no-such-folder" / "cat.sqlite";
    const std::string msg = error_of([&] { Database db(path, OpenMode::create); });
    EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
}

TEST(Database, StatementChecksBindsAndSteps) {
    TempDir dir;
    Database db(dir / "x.sqlite", OpenMode::create);
    db.exec("CREATE TABLE t (a INTEGER NOT NULL UNIQUE)");
    Statement ins(db, "INSERT INTO t (a) VALUES (?1)");
    EXPECT_THROW(ins.bind(2, 5), DbError);  // no parameter 2
    ins.bind(1, 5);
    ins.run();
    ins.bind(1, 5);
    try {
        ins.step();
        FAIL() << "a UNIQUE violation must throw";
    } catch (const DbError& e) {
        EXPECT_EQ(e.extended_rc(), 2067) << "SQLITE_CONSTRAINT_UNIQUE";
        EXPECT_EQ(e.sql(), "INSERT INTO t (a) VALUES (?1)");
        EXPECT_NE(std::string(e.what()).find("x.sqlite"), std::string::npos) << e.what();
    }
    EXPECT_THROW(Statement(db, "SELEKT 1"), DbError);
}

TEST(Database, TransactionRollsBackUnlessCommitted) {
    TempDir dir;
    Database db(dir / "x.sqlite", OpenMode::create);
    db.exec("CREATE TABLE t (a INTEGER)");
    {
        Transaction tx(db);
        db.exec("INSERT INTO t VALUES (1)");
    }
    {
        Transaction tx(db);
        db.exec("INSERT INTO t VALUES (2)");
        tx.commit();
    }
    try {
        Transaction tx(db);
        db.exec("INSERT INTO t VALUES (3)");
        throw std::runtime_error("boom");
    } catch (const std::runtime_error&) {
    }
    Statement st(db, "SELECT group_concat(a) FROM t");
    ASSERT_TRUE(st.step());
    EXPECT_EQ(st.column_text(0), "2");
}

TEST(CatalogSchema, NewCatalogHasTheLatestVersionWalAndEveryTable) {
    TempDir dir;
    Catalog cat(dir / "cat.sqlite", OpenMode::create);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
    EXPECT_GE(latest_schema_version(), 1);
    Database& db = cat.database();
    EXPECT_EQ(db.pragma_int("application_id"), catalog_application_id);
    EXPECT_EQ(db.pragma_int("foreign_keys"), 1);
    Statement jm(db, "PRAGMA journal_mode");
    ASSERT_TRUE(jm.step());
    EXPECT_EQ(jm.column_text(0), "wal");
    const auto t = tables(db);
    for (const char* name :
         {"sites", "sources", "site_value_sets", "profiles", "incomplete_profiles", "runs", "pv_arrays"})
        EXPECT_TRUE(t.count(name)) << name;
    // One row per value, for reading: a view of site_value_sets (schema v6).
    Statement view(db, "SELECT type FROM sqlite_master WHERE name = 'site_values'");
    ASSERT_TRUE(view.step());
    EXPECT_EQ(view.column_text(0), "view");
}

TEST(CatalogSchema, MigrationsAreNumberedInOrderAndRunOnce) {
    const auto& steps = migrations();
    for (std::size_t i = 0; i < steps.size(); ++i) EXPECT_EQ(steps[i].version, static_cast<int>(i) + 1);
    TempDir dir;
    Database db(dir / "cat.sqlite", OpenMode::create);
    EXPECT_EQ(migrate(db), static_cast<int>(steps.size()));
    EXPECT_EQ(db.pragma_int("user_version"), latest_schema_version());
    EXPECT_EQ(migrate(db), 0);
    // Reopening an up-to-date catalog changes nothing.
    { Catalog again(dir / "cat.sqlite", OpenMode::read_write); }
    EXPECT_EQ(db.pragma_int("user_version"), latest_schema_version());
}

// A catalog written by an older bdisp (only the first steps applied) is brought forward on open
// for writing, keeping its rows; opening it read-only asks for that first.
TEST(CatalogSchema, AnOlderCatalogIsMigratedForwardKeepingItsRows) {
    TempDir dir;
    const auto path = dir / "old.sqlite";
    {
        Database db(path, OpenMode::create);
        Transaction tx(db);
        db.exec(migrations().front().sql);
        db.exec("PRAGMA user_version = 1");
        db.exec("INSERT INTO sites (name, lat_deg, lon_deg, created_at) VALUES ('old', 1.0, 2.0, 0)");
        tx.commit();
    }
    if (latest_schema_version() > 1) {
        EXPECT_THROW(Catalog(path, OpenMode::read_only), DbError);
    }
    Catalog cat(path, OpenMode::read_write);
    EXPECT_EQ(cat.schema_version(), latest_schema_version());
    ASSERT_TRUE(cat.find_site("old"));
    EXPECT_EQ(cat.find_site("old")->lon_deg, 2.0);
}

TEST(CatalogSchema, AFailedMigrationStepLeavesTheOldVersion) {
    TempDir dir;
    Database db(dir / "cat.sqlite", OpenMode::create);
    migrate(db);
    // A step whose SQL fails half-way: its transaction rolls back, user_version stays.
    const int v = latest_schema_version();
    try {
        Transaction tx(db);
        db.exec("CREATE TABLE half_done (a INTEGER)");
        db.exec("PRAGMA user_version = " + std::to_string(v + 1));
        db.exec("CREATE TABLE sites (x)");  // already exists: fails
        tx.commit();
    } catch (const DbError&) {
    }
    EXPECT_EQ(db.pragma_int("user_version"), v);
    EXPECT_FALSE(tables(db).count("half_done"));
}

TEST(CatalogSchema, ATextFileIsNotACatalog) {
    TempDir dir;
    const auto path = dir / "notes.txt";
    std::ofstream(path) << "these are my notes, not a database\n" << std::string(2000, 'x');
    const std::string msg = error_of([&] { Catalog cat(path, OpenMode::create); });
    EXPECT_NE(msg.find(path.string() + " is not a bdisp catalog"), std::string::npos) << msg;
    std::ifstream in(path);
    std::string first;
    std::getline(in, first);
    EXPECT_EQ(first, "these are my notes, not a database") << "the file must be left alone";
}

TEST(CatalogSchema, SomeoneElsesSqliteDatabaseIsNotACatalog) {
    TempDir dir;
    const auto path = dir / "other.sqlite";
    {
        Database db(path, OpenMode::create);
        db.exec("CREATE TABLE customers (id INTEGER PRIMARY KEY, name TEXT)");
    }
    std::string msg = error_of([&] { Catalog cat(path, OpenMode::create); });
    EXPECT_NE(msg.find("is a SQLite database but not a bdisp catalog"), std::string::npos) << msg;
    {
        Database db(path, OpenMode::read_write);
        db.exec("PRAGMA application_id = 1234; PRAGMA user_version = 1");
    }
    msg = error_of([&] { Catalog cat(path, OpenMode::read_write); });
    EXPECT_NE(msg.find("not a bdisp catalog (application_id 0x4d2"), std::string::npos) << msg;
}

TEST(CatalogSchema, ACatalogOfANewerSchemaIsRefused) {
    TempDir dir;
    const auto path = dir / "cat.sqlite";
    { Catalog cat(path, OpenMode::create); }
    {
        Database db(path, OpenMode::read_write);
        db.exec("PRAGMA user_version = " + std::to_string(latest_schema_version() + 1));
    }
    const std::string msg = error_of([&] { Catalog cat(path, OpenMode::read_write); });
    EXPECT_NE(msg.find("newer than this bdisp"), std::string::npos) << msg;
}

TEST(CatalogSchema, AMissingCatalogIsAnErrorWhenNotCreating) {
    TempDir dir;
    const std::string msg = error_of([&] { Catalog cat(dir / "absent.sqlite", OpenMode::read_only); });
    EXPECT_NE(msg.find("absent.sqlite does not exist"), std::string::npos) << msg;
    EXPECT_FALSE(std::filesystem::exists(dir / "absent.sqlite"));
}

// A write-protected file. As root, permissions do not stop writes, so the open runs in a child
// process that has dropped to the unprivileged uid/gid 65534 ("nobody").
TEST(CatalogSchema, AReadOnlyCatalogIsOneClearError) {
    TempDir dir;
    const auto path = dir / "cat.sqlite";
    { Catalog cat(path, OpenMode::create); }
    ASSERT_EQ(chmod(path.c_str(), 0444), 0);
    ASSERT_EQ(chmod(dir.path().c_str(), 0755), 0);
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
        close(fds[0]);
        if (geteuid() == 0 && (setgid(65534) != 0 || setuid(65534) != 0)) _exit(3);
        std::string msg = "(opened)";
        try {
            Catalog cat(path, OpenMode::read_write);
        } catch (const DbError& e) {
            msg = e.what();
        }
        if (write(fds[1], msg.data(), msg.size()) < 0) _exit(4);
        _exit(0);
    }
    close(fds[1]);
    std::string msg;
    char buf[512];
    for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<std::size_t>(n));
    close(fds[0]);
    int status = 0;
    waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
    EXPECT_NE(msg.find(path.string() + " is read-only"), std::string::npos) << msg;
    // Reading it works.
    Catalog reader(path, OpenMode::read_only);
    EXPECT_EQ(reader.schema_version(), latest_schema_version());
}
