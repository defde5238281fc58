#!/usr/bin/env python3
"""`make mutate`: mutation score of firmware/core and firmware/app against the
fast C tests (universalmutator), and of the host log readers against their
pytest file (mutmut).

C part.  universalmutator (PyPI) writes every mutant of each source file;
mutants that change only a comment are dropped, identical ones merged, and a
seeded sample is drawn per file (--per-file; the whole set with 0).  Each
mutant is compiled like the tests (-Werror, UBSan, both builds) into only the
objects it touches, linked into the test binaries that use them, and those
are run (tests/c/test_*.c, the same binaries as `make test-c`).  A mutant that
does not compile is stillborn and not counted; one that fails or crashes a
test, or runs past the time limit, is killed; one that passes every test
survived.  The score is killed / (killed + survived) per directory.

Python part (--host): mutmut over host/wheeltherm/logio.py (the CAN log
readers and writers) against tests/py/test_logio.py, in a scratch copy laid
out as mutmut expects; a seeded sample (--host-sample).

Writes build/mutation/results.json (read by tools/bench.py) and prints the
score and every surviving mutant.  Runs at nice 19, one mutant at a time.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import logging
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# the venv with universalmutator and mutmut (make mutate installs them into .venv)
VENV_BIN = Path(os.environ.get("WT_MUTATE_VENV", REPO / ".venv")) / "bin"
GEN = REPO / "build" / "gen"
OUT = REPO / "build" / "mutation"
log = logging.getLogger("mutate")

CC = os.environ.get("CC", "cc")
CWARN = ["-Wall", "-Wextra", "-Wconversion", "-Werror", "-std=c11", "-pedantic"]
CFLAGS = ["-O1", "-g0", "-fsanitize=undefined", "-fno-sanitize-recover=undefined"]
REF = ["-DWT_REFERENCE_DOUBLE"]
TEST_TIMEOUT_S = 60

CORE = ["firmware/core/wt_model.c", "firmware/core/wt_params.c"]
APP = ["firmware/app/wt_app.c", "firmware/app/wt_inputs.c", "firmware/app/wt_crc.c"]
GENERATED = [str(GEN / "wt_params_table.c"), str(GEN / "wheeltherm_can.c")]
MUTATED = CORE + ["firmware/core/wt_num.h"] + APP
RECORDED = REPO / "tests" / "mutation" / "baseline.json"

# wt_num.h's Cortex-M4 products (#ifdef WT_NUM_ARM_DSP) are compiled by no host
# test: its mutants are also run through tests/arm/wt_num_dsp_check.c on the M4
# under QEMU, as `make test` runs it (tests/py/test_arm_num.py).
ARM_CC = os.environ.get("ARM_CC", "arm-none-eabi-gcc")
sys.path.insert(0, str(REPO / "tools" / "arm"))
from mps2_replay import QEMU as QEMU_ARM, qemu_cmd  # noqa: E402
ARM_FLAGS = ["-O2", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=soft", "-ffunction-sections", "-fdata-sections",
             "-DWT_NUM_SATURATE_HOOK=wt_num_check_saturated"]
ARM_LINK = ["-T", str(REPO / "firmware/ports/mps2/mps2_an386.ld"), "--specs=rdimon.specs", "--specs=nano.specs",
            "-Wl,--gc-sections"]
M4_CHECKED = {"firmware/core/wt_num.h"}


def source_hashes(root: Path = REPO) -> dict[str, str]:
    """sha256 of each mutated source: what a score was measured on.  A
    recorded score holds for today's firmware only while these are equal."""
    return {src: hashlib.sha256((root / src).read_bytes()).hexdigest() for src in MUTATED}


def changed_sources(measured: dict, root: Path = REPO) -> list[str]:
    """The mutated sources that differ from those a run measured."""
    then = measured.get("sources_sha256", {})
    return [src for src, h in source_hashes(root).items() if then.get(src) != h]


def head_commit(root: Path = REPO) -> str | None:
    """The commit checked out at root, "+changes" when a mutated source differs
    from it; None outside a git work tree (a snapshot: give --commit)."""
    r = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True)
    if r.returncode != 0:
        return None
    dirty = subprocess.run(["git", "-C", str(root), "diff", "--quiet", "HEAD", "--", *MUTATED]).returncode != 0
    return r.stdout.strip() + ("+changes" if dirty else "")


def measured_stamp(commit: str | None) -> dict:
    return {"commit": commit or head_commit(), "sources_sha256": source_hashes(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


@dataclass
class Obj:
    """One translation unit in one build (ref or fix)."""
    src: str
    ref: bool

    @property
    def key(self) -> str:
        return f"{Path(self.src).stem}_{'ref' if self.ref else 'fix'}"


def test_binaries() -> dict[str, list[Obj]]:
    """Test binary -> its objects, as tests/c/tests.mk builds them."""
    bins: dict[str, list[Obj]] = {}
    for t in sorted((REPO / "tests" / "c").glob("test_*.c")):
        src = str(t.relative_to(REPO))
        name = t.stem
        if name.startswith("test_core_"):
            bins[name + "_ref"] = [Obj(src, True)] + [Obj(s, True) for s in CORE]
            bins[name + "_fix"] = [Obj(src, False)] + [Obj(s, False) for s in CORE] + [Obj(GENERATED[0], False)]
        elif name.startswith("test_params_"):
            bins[name] = [Obj(src, True)] + [Obj(s, True) for s in CORE]
        elif name == "test_num":
            bins[name] = [Obj(src, False)]
        else:
            bins[name] = ([Obj(src, False)] + [Obj(s, False) for s in CORE + APP]
                          + [Obj(g, False) for g in GENERATED])
    return bins


def compile_obj(o: Obj, src_path: Path, out: Path, inc_root: Path) -> bool:
    inc = [f"-I{inc_root / 'firmware/core'}", f"-I{inc_root / 'firmware/app'}", f"-I{GEN}",
           f"-I{REPO / 'tests/c'}"]
    cmd = [CC, *CWARN, *CFLAGS, *(REF if o.ref else []), *inc, "-c", str(src_path), "-o", str(out)]
    return subprocess.run(cmd, cwd=REPO, capture_output=True).returncode == 0


def link(objs: list[Path], out: Path) -> bool:
    cmd = [CC, *CFLAGS, *map(str, objs), "-lcmocka", "-lm", "-o", str(out)]
    return subprocess.run(cmd, capture_output=True).returncode == 0


def run_test(binary: Path) -> bool:
    """True if the test binary passes."""
    try:
        r = subprocess.run([str(binary)], cwd=REPO, capture_output=True, timeout=TEST_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return False
    return r.returncode == 0


def m4_check_passes(tree: Path, out: Path) -> bool:
    """Whether wt_num_dsp_check, built against tree's headers, passes on the M4 under QEMU."""
    cmd = [ARM_CC, *CWARN, *ARM_FLAGS, *ARM_LINK, f"-I{tree / 'firmware/core'}",
           str(REPO / "tests/arm/wt_num_dsp_check.c"), str(REPO / "firmware/ports/mps2/wt_mps2_vectors.c"),
           "-o", str(out)]
    if subprocess.run(cmd, capture_output=True).returncode != 0:
        return False
    try:
        r = subprocess.run(qemu_cmd(out), capture_output=True, timeout=TEST_TIMEOUT_S, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return False
    return r.returncode == 0


def strip_comments(text: str) -> str:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.sub(r"\s+", " ", text).strip()


@dataclass
class Mutant:
    file: str
    path: Path
    line: int = 0
    before: str = ""
    after: str = ""
    status: str = ""


@dataclass
class Result:
    generated: int = 0
    comment_only: int = 0
    duplicate: int = 0
    sampled: int = 0
    stillborn: int = 0
    killed: int = 0
    survived: list = field(default_factory=list)


def generate(src: str, work: Path) -> list[Mutant]:
    d = work / (Path(src).name + ".mutants")
    d.mkdir(parents=True)
    subprocess.run([str(VENV_BIN / "mutate"), str(REPO / src), "c", "--noCheck", "--mutantDir", str(d)],
                   cwd=work, check=True, capture_output=True)
    return [Mutant(src, p) for p in sorted(d.iterdir())]


def describe(m: Mutant, original: list[str]) -> None:
    new = m.path.read_text().splitlines()
    for op in difflib.SequenceMatcher(a=original, b=new, autojunk=False).get_opcodes():
        if op[0] != "equal":
            m.line = op[1] + 1
            m.before = " ".join(original[op[1]:op[2]]).strip()
            m.after = " ".join(new[op[3]:op[4]]).strip()
            return


class Builder:
    """Objects of the unmutated tree, built once; a mutant rebuilds what it touches."""

    def __init__(self, work: Path) -> None:
        self.work = work
        self.base = work / "base"
        self.base.mkdir()
        self.bins = test_binaries()
        self.objs = {o.key: o for objs in self.bins.values() for o in objs}
        # The app's reference build is linked by no C test, only into the host
        # library (make build): compiled here too, so that a mutant that breaks
        # it is stillborn, not a survivor.
        self.objs.update({Obj(s, True).key: Obj(s, True) for s in APP})
        for o in self.objs.values():
            if not compile_obj(o, REPO / o.src, self.base / f"{o.key}.o", REPO):
                raise SystemExit(f"mutate: the unmutated tree does not compile ({o.src})")
        for name, objs in self.bins.items():
            exe = self.base / name
            if not link([self.base / f"{o.key}.o" for o in objs], exe) or not run_test(exe):
                raise SystemExit(f"mutate: {name} fails on the unmutated tree: fix that first")
        self.m4 = shutil.which(ARM_CC) is not None and shutil.which(QEMU_ARM) is not None
        if not self.m4:
            log.warning("no %s or %s: wt_num.h's M4 products go unchecked (tools/setup.sh installs both)",
                        ARM_CC, QEMU_ARM)
        elif not m4_check_passes(REPO, self.base / "wt_num_dsp_check.elf"):
            raise SystemExit("mutate: wt_num_dsp_check fails on the unmutated tree: fix that first")

    def try_mutant(self, m: Mutant) -> str:
        mdir = self.work / "m"
        shutil.rmtree(mdir, ignore_errors=True)
        mdir.mkdir()
        rebuilt: dict[str, Path] = {}
        tree = REPO
        if m.file.endswith(".h"):
            # a header: a private copy of the firmware tree, everything recompiled from it
            tree = mdir / "tree"
            shutil.copytree(REPO / "firmware", tree / "firmware")
            shutil.copy(m.path, tree / m.file)
            for key, o in self.objs.items():
                src = tree / o.src if o.src.startswith("firmware/") else REPO / o.src
                if not compile_obj(o, src, mdir / f"{key}.o", tree):
                    return "stillborn"
                rebuilt[key] = mdir / f"{key}.o"
        else:
            src = mdir / Path(m.file).name
            shutil.copy(m.path, src)
            for key, o in self.objs.items():
                if o.src == m.file:
                    if not compile_obj(o, src, mdir / f"{key}.o", REPO):
                        return "stillborn"
                    rebuilt[key] = mdir / f"{key}.o"
        for name, objs in self.bins.items():
            if not any(o.key in rebuilt for o in objs):
                continue
            exe = mdir / name
            if not link([rebuilt.get(o.key, self.base / f"{o.key}.o") for o in objs], exe):
                return "stillborn"
            if not run_test(exe):
                return "killed"
        if self.m4 and m.file in M4_CHECKED and not m4_check_passes(tree, mdir / "wt_num_dsp_check.elf"):
            return "killed"
        return "survived"


def c_mutation(per_file: int, seed: int, only: list[str] | None) -> dict:
    results: dict[str, Result] = {}
    survivors = []
    with tempfile.TemporaryDirectory(prefix="wt-mutate-") as tmp:
        work = Path(tmp)
        builder = Builder(work)
        for src in MUTATED:
            if only and src not in only:
                continue
            directory = str(Path(src).parent)
            r = results.setdefault(directory, Result())
            original_text = (REPO / src).read_text()
            original = original_text.splitlines()
            base_code = strip_comments(original_text)
            mutants = generate(src, work)
            r.generated += len(mutants)
            seen: set[str] = set()
            kept: list[Mutant] = []
            for m in mutants:
                text = m.path.read_text()
                code = strip_comments(text)
                if code == base_code:
                    r.comment_only += 1
                    continue
                h = hashlib.sha1(code.encode()).hexdigest()
                if h in seen:
                    r.duplicate += 1
                    continue
                seen.add(h)
                kept.append(m)
            if per_file and len(kept) > per_file:
                kept = random.Random(f"{seed}:{src}").sample(kept, per_file)
            r.sampled += len(kept)
            t0 = time.monotonic()
            for i, m in enumerate(kept):
                describe(m, original)
                m.status = builder.try_mutant(m)
                if m.status == "stillborn":
                    r.stillborn += 1
                elif m.status == "killed":
                    r.killed += 1
                else:
                    r.survived.append(m)
                    survivors.append({"file": m.file, "line": m.line, "before": m.before, "after": m.after})
                if sys.stderr.isatty():
                    print(f"\r{src}: {i + 1}/{len(kept)}", end="", file=sys.stderr)
            if sys.stderr.isatty():
                print(file=sys.stderr)
            log.info("%s: %d sampled of %d, %.0f s", src, len(kept), len(mutants), time.monotonic() - t0)
    per_dir = {}
    for d, r in results.items():
        valid = r.killed + len(r.survived)
        per_dir[d] = {"generated": r.generated, "comment_only": r.comment_only, "duplicate": r.duplicate,
                      "sampled": r.sampled, "stillborn": r.stillborn, "killed": r.killed,
                      "survived": len(r.survived), "score": round(r.killed / valid, 4) if valid else None}
    return {"directories": per_dir, "survivors": survivors,
            "sampling": {"per_file": per_file, "seed": seed}}


HOST_FILE = "host/wheeltherm/logio.py"
HOST_TESTS = ("test_logio.py", "test_session.py", "realdata.py", "pytest.ini")  # the readers' tests and their helpers


def recheck(results: dict, only: list[str] | None = None) -> dict:
    """Run the survivors of an earlier run again, against the tests as they are
    now (the same mutants: regenerated, matched by line and text).  Valid when
    the firmware is unchanged and tests were only added: a killed mutant stays
    killed.  A survivor now stillborn (a build the earlier run did not compile)
    leaves the count."""
    if "measured" in results:
        changed = changed_sources(results["measured"])
        if changed:
            raise SystemExit("mutate: --recheck is valid only on the firmware the run measured; changed since: "
                             + ", ".join(changed) + " (run `make mutate` again)")
    survivors = results["survivors"]
    left = []
    with tempfile.TemporaryDirectory(prefix="wt-mutate-") as tmp:
        work = Path(tmp)
        builder = Builder(work)
        for src in sorted({s["file"] for s in survivors}):
            wanted = [s for s in survivors if s["file"] == src]
            if only and src not in only:
                left.extend(wanted)
                continue
            original = (REPO / src).read_text().splitlines()
            for m in generate(src, work):
                describe(m, original)
                match = next((s for s in wanted if s["line"] == m.line and s["after"] == m.after
                              and s["before"] == m.before), None)
                if match is None:
                    continue
                wanted.remove(match)
                status = builder.try_mutant(m)
                d = results["directories"][str(Path(src).parent)]
                if status in ("killed", "stillborn"):
                    d[status] += 1
                    d["survived"] -= 1
                    log.info("now %s: %s:%d %s", status, src, m.line, m.after)
                else:
                    left.append(match)
            left.extend(wanted)  # not regenerated: the source changed; kept as survivors
    for d in results["directories"].values():
        valid = d["killed"] + d["survived"]
        d["score"] = round(d["killed"] / valid, 4) if valid else None
    results["survivors"] = left
    results["rechecked"] = True
    return results


def host_mutation(sample: int, seed: int) -> dict:
    """mutmut over the log readers in a scratch copy laid out as mutmut expects
    (src/wheeltherm), against tests/py/test_logio.py only.  mutmut generates
    every mutant on a first call that matches none; a seeded sample of them is
    then run."""
    with tempfile.TemporaryDirectory(prefix="wt-mutmut-") as tmp:
        root = Path(tmp)
        shutil.copytree(REPO / "host" / "wheeltherm", root / "src" / "wheeltherm",
                        ignore=shutil.ignore_patterns("__pycache__"))
        (root / "tests" / "py").mkdir(parents=True)
        for name in HOST_TESTS:
            shutil.copy(REPO / "tests" / "py" / name, root / "tests" / "py" / name)
        for d in ("data", "dbc"):
            shutil.copytree(REPO / d, root / d)
        (root / "setup.cfg").write_text(
            "[mutmut]\nsource_paths=src/wheeltherm/logio.py\n"
            "pytest_add_cli_args_test_selection=tests/py/test_logio.py\n"
            "also_copy=\n    src/wheeltherm\n    data\n    dbc\n    tests\n")
        env = dict(os.environ, WHEELTHERM_LIB_REF=str(REPO / "build/lib/libwheeltherm_ref.so"),
                   WHEELTHERM_LIB_FIX=str(REPO / "build/lib/libwheeltherm_fix.so"))
        mutmut = [str(VENV_BIN / "mutmut"), "run", "--max-children", "1"]
        first = subprocess.run(mutmut + ["wheeltherm.logio.x_no_such_function*"], cwd=root, env=env,
                               capture_output=True, text=True)
        meta_path = root / "mutants" / "src" / "wheeltherm" / "logio.py.meta"
        if not meta_path.exists():
            return {"file": HOST_FILE, "error": (first.stdout[-1500:] + first.stderr[-1500:]).strip()}
        names = sorted(json.loads(meta_path.read_text())["exit_code_by_key"])
        chosen = sorted(random.Random(f"{seed}:{HOST_FILE}").sample(names, min(sample, len(names)))) \
            if sample else names
        subprocess.run(mutmut + chosen, cwd=root, env=env, capture_output=True, text=True)
        meta = json.loads(meta_path.read_text())
        codes = meta["exit_code_by_key"]
        spans = meta.get("source_span_by_key", {})
        counts = {"killed": 0, "survived": 0, "no_tests": 0, "not_run": 0}
        survivors = []
        for n in chosen:
            code = codes.get(n)
            if code is None:
                counts["not_run"] += 1
            elif code == 0:
                counts["survived"] += 1
                shown = subprocess.run([str(VENV_BIN / "mutmut"), "show", n], cwd=root, env=env,
                                       capture_output=True, text=True).stdout
                diff = [ln for ln in shown.splitlines() if ln[:1] in "-+" and ln[:3] not in ("---", "+++")]
                survivors.append({"name": n, "line": (spans.get(n) or [None])[0], "diff": diff})
            elif code == 5:
                counts["no_tests"] += 1
            else:
                counts["killed"] += 1
        valid = counts["killed"] + counts["survived"]
        return {"file": HOST_FILE, "tests": "tests/py/test_logio.py", "generated": len(names),
                "sampled": len(chosen), **counts,
                "score": round(counts["killed"] / valid, 4) if valid else None, "survivors": survivors}


EQUIVALENT = REPO / "tests" / "mutation" / "equivalent.tsv"


def mark_equivalent(results: dict) -> None:
    """Split the survivors into those judged equivalent (EQUIVALENT, matched by
    file and text) and the rest; score per directory over the non-equivalent."""
    known = set()
    if EQUIVALENT.exists():
        for line in EQUIVALENT.read_text().splitlines():
            if line and not line.startswith("#"):
                known.add(tuple(line.split("\t")))
    for d, v in results["directories"].items():
        eq = [s for s in results["survivors"] if str(Path(s["file"]).parent) == d
              and (s["file"], s["before"], s["after"]) in known]
        v["survived_equivalent"] = len(eq)
        valid = v["killed"] + v["survived"] - len(eq)
        v["score_non_equivalent"] = round(v["killed"] / valid, 4) if valid else None
    for s in results["survivors"]:
        s["equivalent"] = (s["file"], s["before"], s["after"]) in known


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-file", type=int, default=60, help="mutants sampled per source file (0: all)")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--only", nargs="*", help="only these source files (repository paths)")
    ap.add_argument("--host", action="store_true", help="also mutmut over the host log readers")
    ap.add_argument("--host-sample", type=int, default=200, help="host mutants sampled (0: all)")
    ap.add_argument("--host-only", action="store_true",
                    help="only the host part, added to the C results already in --output")
    ap.add_argument("--recheck", action="store_true",
                    help="run only the survivors in --output again (after adding tests)")
    ap.add_argument("--commit", help="the commit measured (default: git HEAD; a snapshot without .git needs it)")
    ap.add_argument("-o", "--output", type=Path, default=OUT / "results.json")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    try:
        os.nice(19)
    except OSError:
        pass
    t0 = time.monotonic()
    if args.host_only:
        results = (json.loads(args.output.read_text()) if args.output.exists()
                   else {"directories": {}, "survivors": [], "sampling": {"per_file": args.per_file, "seed": args.seed}})
    elif args.recheck:
        results = recheck(json.loads(args.output.read_text()), args.only)
    else:
        stamp = measured_stamp(args.commit)   # before: the sources as the mutants were made from them
        results = c_mutation(args.per_file, args.seed, args.only)
        results["measured"] = stamp
    if args.recheck:
        results["rechecked_with_tests_of"] = measured_stamp(args.commit)["commit"]
    if args.host or args.host_only:
        results["host"] = host_mutation(args.host_sample, args.seed)
    mark_equivalent(results)
    earlier = results.get("seconds", 0.0) if (args.host_only or args.recheck) else 0.0
    results["seconds"] = round(time.monotonic() - t0 + earlier, 1)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(results, indent=2) + "\n")
    print(f"{'directory':<16} {'sampled':>8} {'stillborn':>9} {'killed':>7} {'survived':>8} {'score':>7}"
          f" {'equivalent':>10} {'non-equivalent score':>21}")
    for d, r in results["directories"].items():
        score = f"{100 * r['score']:.1f} %" if r["score"] is not None else "-"
        ne = r["score_non_equivalent"]
        ne_text = f"{100 * ne:.1f} %" if ne is not None else "-"
        print(f"{d:<16} {r['sampled']:>8} {r['stillborn']:>9} {r['killed']:>7} {r['survived']:>8} {score:>7}"
              f" {r['survived_equivalent']:>10} {ne_text:>21}")
    if "host" in results:
        h = results["host"]
        if "error" in h:
            print(f"host (mutmut) {h['file']}: failed: {h['error']}")
        else:
            score = f"{100 * h['score']:.1f} %" if h["score"] is not None else "-"
            print(f"{'host (mutmut)':<16} {h['sampled']:>8} {'-':>9} {h['killed']:>7} {h['survived']:>8} {score:>7}"
                  f"  ({h['no_tests']} without a covering test, of {h['generated']} generated in {h['file']})")
    per_file = results["sampling"]["per_file"]
    print(f"sampling: {per_file or 'all'} per file, seed {results['sampling']['seed']}; {results['seconds']} s")
    if "measured" in results:
        print(f"measured on commit {results['measured']['commit']} ({results['measured']['date']})"
              + (f", rechecked with the tests of {results['rechecked_with_tests_of']}"
                 if "rechecked_with_tests_of" in results else ""))
    print("surviving mutants (= judged equivalent in tests/mutation/equivalent.tsv):")
    for s in results["survivors"]:
        print(f"  {'=' if s['equivalent'] else '!'} {s['file']}:{s['line']}: {s['before']}  ->  {s['after']}")
    for s in results.get("host", {}).get("survivors", []):
        print(f"  {HOST_FILE}:{s['line']}: {s['name']}: {' | '.join(s.get('diff', []))}")
    print(f"written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
