#!/usr/bin/env python3
"""A small hostile run against the bdisp binary (hostile input, docs/hostile.md): mutants made from real inputs, run
through the real commands, classified by outcome. Not part of ./run test (it takes minutes); the
figures it prints are in docs/hostile.md.

  tests/hostile/run_mutants.py --bdisp build-asan/tools/bdisp [--n 40] [--seed 16] [--timeout 30]

Inputs: the GRIB files of ../shared/realdata (or $BDISP_REALDATA), the sample balloon and wind
profile of samples/, and a catalog made by `bdisp synth` + `bdisp ingest` in a temporary folder.
Outcomes: ok (exit 0), refused (exit 1 or 2 with every stderr line bdisp's own), crash (a signal,
or a sanitizer report), hang (the timeout); apart, the ecCodes crashes and hangs that a supervised
decode worker contained (the file refused with its sentence); and message defects (a raw ECCODES line, "internal
error", a line without the "bdisp COMMAND:" prefix, or "nan" in a written output).
"""
import argparse, collections, json, os, random, re, shutil, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(cmd, timeout, env):
    try:
        p = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, timeout=timeout, env=env)
        return p.returncode, p.stderr.decode("utf-8", "replace"), False
    except subprocess.TimeoutExpired as e:
        return None, (e.stderr or b"").decode("utf-8", "replace"), True


def classify(command, rc, err, hung, outputs):
    if hung:
        return "hang", []
    sanitizer = re.search(r"ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer)[: ]+(\S+)?", err)
    if sanitizer or "runtime error:" in err:
        kind = sanitizer.group(1) + " " + (sanitizer.group(2) or "") if sanitizer else "UBSan runtime error"
        return "crash: " + kind.strip(), []
    if rc is not None and rc < 0:
        return "crash: signal %d" % -rc, []
    defects = []
    for line in err.splitlines():
        if line.startswith("Try 'bdisp") or not line.strip():
            continue
        if "ECCODES" in line and not line.startswith("bdisp "):
            defects.append("raw ECCODES line")
        elif "internal error" in line:
            defects.append("internal error")
        elif not line.startswith("bdisp " + command + ":"):
            defects.append("line without the bdisp prefix")
    for out in outputs:
        if os.path.exists(out) and re.search(rb"\bnan\b|\binf\b", open(out, "rb").read(), re.I):
            defects.append("nan in the output")
    outcome = {0: "ok", 1: "refused (1)", 2: "refused (2)"}.get(rc, "exit %s" % rc)
    return outcome, sorted(set(defects))


# What the supervised decode workers (ingest/isolated_decoder.cpp) report: a crash or hang of
# ecCodes inside a worker ends that file with a sentence, not bdisp; counted apart.
CONTAINED = [("ecCodes crash in a worker", re.compile(r"ecCodes crashed on message \d+ of .* \((signal [^)]*)\)")),
             ("worker stopped (exit status)", re.compile(r"the decoding worker of .* stopped at message")),
             ("decode timeout in a worker", re.compile(r"decoding .* stopped after [0-9.]+ s"))]


def contained(err):
    found = []
    for name, pattern in CONTAINED:
        m = pattern.search(err)
        if m:
            found.append(name + (": " + m.group(1) if m.groups() else ""))
    return found


def grib_mutants(rng, data, n):
    """Byte flips, 0x00/0xff runs over length fields, truncations, duplicated tails."""
    out = []
    for i in range(n):
        b = bytearray(data)
        kind = rng.choice(["flip", "length", "truncate", "zero-run", "splice"])
        if kind == "flip":
            for _ in range(rng.randint(1, 8)):
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        elif kind == "length":
            # a section length: the first bytes after "GRIB" and after each section start guess
            at = rng.choice([4, 5, 6, 8, 9, 10, 16, 17, 18, 19]) if len(b) > 32 else 0
            b[at] = rng.choice([0x00, 0xff])
        elif kind == "truncate":
            b = b[: rng.randrange(4, len(b))]
        elif kind == "zero-run":
            at, k = rng.randrange(len(b)), rng.randint(1, 64)
            b[at:at + k] = bytes(len(b[at:at + k]))
        else:
            at = rng.randrange(len(b))
            b = b[:at] + b[rng.randrange(len(b)):]
        out.append((kind, bytes(b)))
    return out


EXTREMES = [1e999, 1e300, -1e300, 1e-300, 0, -1, float("nan"), None, True, "12", [], {}]


def balloon_mutants(rng, text, n):
    base = json.loads(text)
    keys = [k for k, v in base.items() if isinstance(v, (int, float))]
    out = []
    for i in range(n):
        j = dict(base)
        kind = rng.choice(["value", "value", "drop", "truncate"])
        if kind == "value":
            k = rng.choice(keys)
            v = rng.choice(EXTREMES)
            s = json.dumps(j).replace('"%s": %s' % (k, json.dumps(base[k])), '"%s": %s' % (
                k, "1e999" if v == 1e999 else ("NaN" if isinstance(v, float) and v != v else json.dumps(v))))
            out.append(("balloon %s" % k, s.encode()))
        elif kind == "drop":
            j.pop(rng.choice(list(j.keys())))
            out.append(("balloon drop", json.dumps(j).encode()))
        else:
            out.append(("balloon truncate", text[: rng.randrange(len(text))].encode()))
    return out


def wind_mutants(rng, n):
    out = []
    for i in range(n):
        rows = ["altitude_m,u_m_s,v_m_s", "0,5,0"]
        v = rng.choice(["1e308", "1e6", "-1e6", "nan", "inf", "199", "1e-320", "x", ""])
        z = rng.choice(["30000", "1e9", "-1e9", "nan", "30000"])
        rows.append("%s,%s,0" % (z, v))
        out.append(("wind", ("\n".join(rows) + "\n").encode()))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bdisp", required=True)
    ap.add_argument("--n", type=int, default=40, help="mutants per input kind")
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--timeout", type=float, default=30.0)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0")
    env.setdefault("LSAN_OPTIONS", "suppressions=" + os.path.join(ROOT, "tests/lsan.supp"))
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1")
    realdata = os.environ.get("BDISP_REALDATA", os.path.join(ROOT, "..", "shared", "realdata"))
    work = tempfile.mkdtemp(prefix="bdisp-hostile-")
    results = collections.Counter()
    defects = collections.Counter()
    caught = collections.Counter()
    examples = {}
    n = 0

    def record(command, kind, rc, err, hung, outputs=()):
        nonlocal n
        n += 1
        outcome, d = classify(command, rc, err, hung, outputs)
        results[(command, outcome)] += 1
        for x in contained(err):
            caught[(command, x)] += 1
        for x in d:
            defects[(command, x)] += 1
            examples.setdefault((command, x), (kind, err.strip().splitlines()[-1:] if err else ""))
        if outcome.startswith(("crash", "hang")):
            examples.setdefault((command, outcome), (kind, err.strip().splitlines()[-3:]))

    try:
        # GRIB mutants through ingest.
        gribs = sorted(f for f in os.listdir(realdata) if f.endswith(".grib")) if os.path.isdir(realdata) else []
        for f in gribs:
            data = open(os.path.join(realdata, f), "rb").read()
            if len(data) > 400000:
                data = data[:400000]  # the first messages are enough, and keep each run short
            for i, (kind, b) in enumerate(grib_mutants(rng, data, a.n // max(1, len(gribs)) + 1)):
                p = os.path.join(work, "m.grib")
                open(p, "wb").write(b)
                db = os.path.join(work, "m.sqlite")
                for x in (db, db + "-wal", db + "-shm"):
                    if os.path.exists(x):
                        os.remove(x)
                rc, err, hung = run([a.bdisp, "ingest", "--db", db, "--site", "s", "--lat", "40", "--lon", "10",
                                     "--no-progress", p], a.timeout, env)
                record("ingest", "grib " + kind, rc, err, hung)
        # Balloon and wind mutants through predict.
        balloon_text = open(os.path.join(ROOT, "samples/balloon-dtft1.json")).read()
        out = os.path.join(work, "t.csv")
        for kind, b in balloon_mutants(rng, balloon_text, a.n):
            p = os.path.join(work, "b.json")
            open(p, "wb").write(b)
            if os.path.exists(out):
                os.remove(out)
            rc, err, hung = run([a.bdisp, "predict", "--balloon", p, "--launch", "2007-02-24T10:00Z", "--out", out,
                                 "--sensitivity", "none", "--thermal", "off", "--to-altitude", "5000"], a.timeout, env)
            record("predict", kind, rc, err, hung, [out])
        for kind, b in wind_mutants(rng, a.n):
            p = os.path.join(work, "w.csv")
            open(p, "wb").write(b)
            if os.path.exists(out):
                os.remove(out)
            rc, err, hung = run([a.bdisp, "predict", "--balloon", os.path.join(ROOT, "samples/balloon-dtft1.json"),
                                 "--launch", "2007-02-24T10:00Z", "--wind-profile", p, "--out", out, "--sensitivity",
                                 "none", "--thermal", "off", "--to-altitude", "5000"], a.timeout, env)
            record("predict", kind, rc, err, hung, [out])
        # Catalog pages overwritten, through profiles and check.
        arch = os.path.join(work, "archive")
        rc, err, _ = run([a.bdisp, "synth", "--out", arch, "--days", "2", "--steps", "6", "--run-hours", "0",
                          "--area", "41/9/39/10.5"], 600, env)
        base = os.path.join(work, "base.sqlite")
        rc, err, _ = run([a.bdisp, "ingest", "--db", base, "--site", "s", "--lat", "39.93", "--lon", "9.7",
                          "--no-progress", arch], 600, env)
        size = os.path.getsize(base)
        for i in range(a.n):
            db = os.path.join(work, "d.sqlite")
            shutil.copy(base, db)
            with open(db, "r+b") as f:
                for _ in range(rng.randint(1, 4)):
                    f.seek(rng.randrange(1, size // 4096) * 4096)
                    f.write(bytes(rng.randrange(256) for _ in range(4096)))
            rc, err, hung = run([a.bdisp, "profiles", "--db", db, "--site", "s"], a.timeout, env)
            record("profiles", "catalog pages", rc, err, hung)
            rc, err, hung = run([a.bdisp, "check", "--db", db], a.timeout, env)
            record("check", "catalog pages", rc, err, hung)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    print("mutant runs: %d (seed %d, %d per kind, timeout %g s)" % (n, a.seed, a.n, a.timeout))
    for (command, outcome), k in sorted(results.items()):
        print("  %-9s %-28s %5d" % (command, outcome, k))
    print("crashes and hangs of ecCodes contained by the decode workers:" + ("" if caught else " none"))
    for (command, x), k in sorted(caught.items()):
        print("  %-9s %-40s %5d" % (command, x, k))
    print("message defects:" + ("" if defects else " none"))
    for (command, d), k in sorted(defects.items()):
        print("  %-9s %-28s %5d   e.g. %s" % (command, d, k, examples.get((command, d))))
    for key, ex in sorted(examples.items()):
        if key[1].startswith(("crash", "hang")):
            print("  example %s %s: %s" % (key[0], key[1], ex))
    return 0


if __name__ == "__main__":
    sys.exit(main())
