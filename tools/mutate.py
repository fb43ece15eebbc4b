# SPDX-License-Identifier: GPL-3.0-or-later
"""Mutation testing of the physics core and the add-on's cache/bake logic with mutmut.

Dev-only: ``make mutate``, never ``make test``.

Usage::

    python tools/mutate.py [MODULE ...] [--minutes-per-module 30] [--report-only]
    python tools/mutate.py MODULE --mutants 'physics.beams.x_walk__mutmut_*' ...

Each module is mutated alone, in its own scratch copy of the repository under
``.cache/mutate/<module>/`` (git-ignored), and its mutants are run against that module's own
test files only (``MODULES`` below), one module after another on one worker: the suite is far
too slow to run whole for every mutant, and a module's behaviour is specified by its own tests.
A module whose run passes ``--minutes-per-module`` is stopped; the mutants it had not reached
are reported as "not run", never as killed.

Results go to ``docs/mutation.json`` (one entry per module, replaced when that module is run
again, with the date, the duration and the mutmut version) and ``docs/testing.md`` is
regenerated from it (``--report-only`` regenerates it without running anything). A surviving
mutant is either equivalent (no accepted input tells it from the original), listed with its
reason under ``[equivalent]`` in ``tools/mutation_equivalent.toml``; or a real change that no
independent check can resolve, listed with its measured size under ``[accepted]`` there (still
counted as survived); or a missing test, listed as such in the report.

``--mutants`` runs a slice: only the mutants matching mutmut's name globs (every mutant of the
functions named, e.g. after a change to them or to the tests that cover them), in a scratch
copy of its own, merged into the module's recorded run: the sliced functions' results replace
theirs, the others' stay from the run that recorded them (whose commit the entry keeps, with
each slice's). A slice refuses to merge when a function outside it has changed since that run
(its mutants, numbered per function, would not be the recorded ones).
"""

from __future__ import annotations

import argparse
import ast
import datetime as dt
import difflib
import fnmatch
import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCRATCH = REPO / ".cache" / "mutate"
RESULTS = REPO / "docs" / "mutation.json"
REPORT = REPO / "docs" / "testing.md"
EQUIVALENT = REPO / "tools" / "mutation_equivalent.toml"

# Module -> its own test files, in the order of value (what a wrong number in it costs a user).
MODULES: dict[str, list[str]] = {
    "physics/chemistry.py": ["tests/physics/test_emission.py", "tests/physics/test_light.py"],
    "physics/deposition.py": ["tests/physics/test_deposition.py", "tests/physics/test_spectra.py"],
    "physics/beams.py": [
        "tests/physics/test_beams.py",
        "tests/physics/test_stability.py",
        "tests/physics/test_beams_exact.py",
        "tests/physics/test_pool.py",
    ],
    "physics/voxels.py": ["tests/physics/test_voxels.py", "tests/physics/test_spread_deposit.py"],
    "physics/sheets.py": ["tests/physics/test_sheets.py"],
    "physics/spread.py": ["tests/physics/test_spread_deposit.py", "tests/physics/test_light.py"],
    "physics/rgb.py": ["tests/physics/test_rgb.py"],
    "physics/colorimetry.py": ["tests/physics/test_colorimetry.py", "tests/physics/test_rgb.py"],
    "physics/vdb.py": ["tests/physics/test_vdb.py"],
    "physics/brightness.py": ["tests/physics/test_light.py", "tests/physics/test_emission.py"],
    "physics/extinction.py": ["tests/physics/test_extinction.py", "tests/physics/test_sky_physics.py"],
    "physics/astronomy.py": [
        "tests/physics/test_astronomy_meeus.py",
        "tests/physics/test_astronomy.py",
        "tests/physics/test_astronomy_series.py",
        "tests/physics/test_sky_physics.py",
    ],
    "physics/stars.py": [
        "tests/physics/test_sky_models.py",
        "tests/physics/test_sky_physics.py",
        "tests/physics/test_colorimetry.py",
    ],
    "physics/nightsky.py": ["tests/physics/test_sky_models.py", "tests/physics/test_sky_physics.py"],
    # The add-on's cache and bake logic, on the real bpy: the tests load these files from the
    # source tree under the names mutmut gives them (tests/blender/addon_source.py). The
    # extension tests that install the zip (test_cache_trust.py, ...) run other module names,
    # which mutmut cannot map to its mutants, so they are not selected here.
    "aurora_addon/cache.py": ["tests/blender/test_cache_manifest.py"],
    "aurora_addon/baking.py": ["tests/blender/test_bake_job.py", "tests/blender/test_bake_apply.py"],
}

# Tests left out of a module's mutation run because one run of them costs more than the rest of
# its tests together (mutmut runs them for every mutant they cover); each still runs in make test.
DESELECT: dict[str, list[str]] = {
    "physics/beams.py": [
        "tests/physics/test_stability.py::test_a_hundred_million_beams_stream_without_allocating_them",
        "tests/physics/test_beams.py::test_streamed_chunks_stay_valid_while_views_of_them_are_kept",
    ],
}

# What a module's figures cover, where that is not the whole module.
NOTES: dict[str, str] = {
    "aurora_addon/baking.py": (
        "run on the real bpy, the module loaded from the source tree and the add-on registered from it "
        "(tests/blender/addon_source.py), so the functions on an aurora object's registered properties "
        "(apply_bake, load_volume, active_aurora, aurora_objects, size_on_disk) and the real bakes "
        "(job_for, cached_bake_is_valid, BakeJob) are tested directly"
    ),
    "aurora_addon/cache.py": (
        "run on the real bpy, the module loaded from the source tree (tests/blender/addon_source.py)"
    ),
}

# mutmut's status words; "detected" means a test failed (or hung) on the mutant.
DETECTED = ("killed", "timeout", "segfault", "caught by type check")
NOT_RUN = ("not checked", "check was interrupted by user")


def _copy_tree(dest: Path) -> None:
    """Copy the tracked (and untracked, not ignored) files of the work tree into ``dest``."""
    if dest.exists():
        shutil.rmtree(dest)
    files = (
        subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
            cwd=REPO,
            check=True,
            capture_output=True,
        )
        .stdout.decode()
        .split("\0")
    )
    for name in filter(None, files):
        src = REPO / name
        if src.is_file() and not name.endswith(".png"):
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def _commit() -> str:
    """The commit the work tree is on, with ``+changes`` when its tracked files differ from it
    (this tool's own outputs, docs/mutation.json and docs/testing.md, aside)."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True)
    dirty = subprocess.run(
        [
            "git",
            "status",
            "--porcelain",
            "--untracked-files=no",
            "--",
            ".",
            ":!docs/mutation.json",
            ":!docs/testing.md",
        ],
        cwd=REPO,
        capture_output=True,
    )
    return head.stdout.strip() + (" +changes" if dirty.stdout.strip() else "")


def _write_config(dest: Path, module: str, tests: list[str]) -> None:
    package = module.split("/")[0]  # physics or aurora_addon
    top = sorted({p.split("/")[0] for p in os.listdir(dest)} - {package, "mutants", "setup.cfg"})
    lines = [
        "[mutmut]",
        f"source_paths={package}",
        f"only_mutate={module}",
        "pytest_add_cli_args_test_selection=",
        *(f"    {t}" for t in tests),
        # -x: a killed mutant stops at its first failing test; no cache files in the copy.
        "pytest_add_cli_args=",
        *(f"    {a}" for a in ("-x", "-q", "-p", "no:cacheprovider")),
        *(f"    --deselect={t}" for t in DESELECT.get(module, [])),
        "also_copy=",
        *(f"    {t}" for t in top),
    ]
    (dest / "setup.cfg").write_text("\n".join(lines) + "\n")


def _mutmut(dest: Path, *args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mutmut", *args], cwd=dest, capture_output=True, text=True, timeout=timeout
    )


def _statuses(dest: Path) -> dict[str, str]:
    out = _mutmut(dest, "results", "--all", "true").stdout
    found = {}
    for line in out.splitlines():
        m = re.match(r"\s*(\S+__mutmut_\d+): (.+)$", line)
        if m:
            found[m.group(1)] = m.group(2).strip()
    return found


def _function_sources(dest: Path, module: str) -> dict[str, str]:
    """Source of every function mutmut wrote into its copy of ``module`` (originals and mutants)."""
    path = dest / "mutants" / module
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    lines = text.splitlines()
    # by line numbers: ast.get_source_segment rescans the text for every one of ~2000 functions
    return {
        node.name: "\n".join(lines[node.lineno - 1 : node.end_lineno])
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and "__mutmut_" in node.name
    }


def _diff(sources: dict[str, str], name: str) -> str:
    """The changed lines of mutant ``name`` against its original (``mutmut show`` is far slower)."""
    function = name.rsplit(".", 1)[-1]
    original = sources.get(function.rsplit("__mutmut_", 1)[0] + "__mutmut_orig")
    mutant = sources.get(function)
    if original is None or mutant is None:
        return "(source not found)"

    def strip(src: str) -> list[str]:  # the function's own name differs between original and mutant
        return [
            ln.replace(function, "f").replace(function.rsplit("__mutmut_", 1)[0] + "__mutmut_orig", "f")
            for ln in src.splitlines()
        ]

    lines = difflib.unified_diff(strip(original), strip(mutant), lineterm="", n=0)
    return "\n".join(ln for ln in lines if ln[:1] in "+-" and not ln.startswith(("---", "+++")))


def _function_hashes(dest: Path, module: str) -> dict[str, str]:
    """mutmut's hash of every function of ``module`` in the run in ``dest`` ({} if none)."""
    meta = dest / "mutants" / (module + ".meta")
    return json.loads(meta.read_text()).get("hash_by_function_name", {}) if meta.exists() else {}


def _hashes_at(commit: str, module: str) -> dict[str, str]:
    """mutmut's hash of every function of ``module`` as it was at ``commit`` ({} when that commit
    is not in the history, e.g. rebased away): the same hash mutmut records, computed from the
    committed source, for runs recorded before hashes were kept."""
    from mutmut.mutation.file_mutation import compute_function_hashes  # noqa: PLC0415  (dev-only)

    shown = subprocess.run(["git", "show", f"{commit}:{module}"], cwd=REPO, capture_output=True, text=True)
    return compute_function_hashes(shown.stdout) if shown.returncode == 0 else {}


def recorded_hashes(entry: dict) -> dict[str, str]:
    """The function hashes of the code a recorded run (without stored hashes) measured: its
    commit's, and for every function a later slice re-ran whole (a ``__mutmut_*`` glob), that
    slice's commit's. A commit marked ``+changes`` (uncommitted edits) or missing gives no hash
    for the functions it covers, so they count as changed and must be re-run."""
    module = entry["module"]
    prefix = module.removesuffix(".py").replace("/", ".") + "."

    def at(commit: str) -> dict[str, str]:
        token = re.match(r"[0-9a-f]{7,40}", commit)
        return {} if token is None or "+changes" in commit.split(";")[0] else _hashes_at(token.group(0), module)

    hashes = at(entry["commit"])
    for part in entry.get("slices", []):
        whole = [p.removesuffix("__mutmut_*") for p in part["mutants"] if p.endswith("__mutmut_*")]
        for function, digest in at(part["commit"]).items():
            if prefix + function in whole:
                hashes[function] = digest
    return hashes


def _function_of(name: str) -> str:
    """The function a mutant belongs to, in mutmut's mangled form (``physics.beams.x_walk``)."""
    return name.rsplit("__mutmut_", 1)[0]


def run_module(
    module: str, tests: list[str], minutes: float, collect_only: bool = False, patterns: list[str] | None = None
) -> dict:
    # a slice runs in a copy of its own, named by its globs, so slices can run side by side
    tag = "-slice-" + hashlib.sha1("\0".join(patterns).encode()).hexdigest()[:8] if patterns else ""
    dest = SCRATCH / (Path(module).stem + tag)
    if collect_only:
        run = json.loads((dest / "run.json").read_text())
        return _collect(dest, module, tests, run, patterns)
    commit = _commit()
    _copy_tree(dest)
    _write_config(dest, module, tests)
    start = time.time()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mutmut", "run", "--max-children", "1", *(patterns or [])],
        cwd=dest,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    stopped = False
    try:
        _, err = proc.communicate(timeout=60.0 * minutes)
    except subprocess.TimeoutExpired:
        stopped = True
        os.killpg(proc.pid, signal.SIGTERM)
        _, err = proc.communicate()
    seconds = time.time() - start
    if proc.returncode not in (0, None) and not stopped:
        tail = err.strip().splitlines()[-5:]
        raise SystemExit(f"mutmut failed on {module}:\n" + "\n".join(tail))
    run = {
        "date": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": commit,
        "seconds": round(seconds),
        "stopped_after_minutes": minutes if stopped else None,
    }
    (dest / "run.json").write_text(json.dumps(run))
    return _collect(dest, module, tests, run, patterns)


def _tests_run(dest: Path) -> list[str]:
    """The test files the run in ``dest`` selected (from its setup.cfg: what ran, not today's map)."""
    cfg = dest / "setup.cfg"
    if not cfg.exists():
        return []
    tests, inside = [], False
    for line in cfg.read_text().splitlines():
        if line.startswith("pytest_add_cli_args_test_selection="):
            inside = True
        elif inside and line.startswith("    "):
            tests.append(line.strip())
        else:
            inside = False
    return tests


def _collect(dest: Path, module: str, tests: list[str], run: dict, patterns: list[str] | None = None) -> dict:
    """The results of the mutmut run in ``dest`` (``run``: its date, seconds and stop); of a
    slice, only its mutants', with every function's hash (to check the merge, :func:`merge_slice`)."""
    tests = _tests_run(dest) or tests
    statuses = _statuses(dest)
    if patterns:
        statuses = {n: s for n, s in statuses.items() if any(fnmatch.fnmatch(n, p) for p in patterns)}
    sources = _function_sources(dest, module)
    survivors = {n: _diff(sources, n) for n, s in sorted(statuses.items()) if s in ("survived", "no tests")}
    counts: dict[str, int] = {}
    for s in statuses.values():
        counts[s] = counts.get(s, 0) + 1
    import mutmut  # noqa: PLC0415  (dev-only; only its version is recorded)

    return {
        "module": module,
        "tests": tests,
        **run,
        "mutmut": mutmut.__version__ if hasattr(mutmut, "__version__") else "3",
        "counts": counts,
        "survivors": survivors,
        "statuses": {n: statuses[n] for n in sorted(statuses)},
        "function_hashes": _function_hashes(dest, module),
    }


def merge_slice(entry: dict | None, part: dict, patterns: list[str]) -> dict:
    """The module's recorded run ``entry`` with the slice ``part`` (run with ``patterns``) merged in.

    Every function with a mutant in the slice takes the slice's results; the others keep the
    recorded ones, which must be of the same code (same mutmut hash), or this refuses.
    """
    if entry is None:
        raise SystemExit(f"{part['module']}: no recorded run to merge a slice into; run the module whole first")
    sliced = {_function_of(n) for n in part["statuses"]}
    if not sliced:
        raise SystemExit(f"{part['module']}: no mutant matches {patterns}")
    module_prefix = part["module"].removesuffix(".py").replace("/", ".") + "."
    old_hashes, new_hashes = entry.get("function_hashes", {}), part["function_hashes"]
    changed = sorted(
        f
        for f in new_hashes
        if module_prefix + f not in sliced and (not old_hashes or old_hashes.get(f) != new_hashes[f])
    )
    if changed:
        raise SystemExit(
            f"{part['module']}: functions changed since the recorded run (or its hashes were not recorded) "
            f"must be in the slice: {changed}"
        )
    kept = {n: s for n, s in entry["statuses"].items() if _function_of(n) not in sliced}
    # A mutant the slice did not run (stopped, or outside its globs) keeps its recorded result
    # where its function is unchanged: the slice's tests include the recorded run's, so a kill
    # stands and a survivor stays one until a run shows otherwise.
    unchanged = {module_prefix + f for f in new_hashes if old_hashes.get(f) == new_hashes[f]}
    unreached = {
        n
        for n in entry["statuses"]
        if _function_of(n) in sliced and _function_of(n) in unchanged and part["statuses"].get(n, NOT_RUN[0]) in NOT_RUN
    }
    statuses = {**kept, **part["statuses"], **{n: entry["statuses"][n] for n in unreached}}
    survivors = {n: d for n, d in entry["survivors"].items() if _function_of(n) not in sliced or n in unreached}
    survivors.update(part["survivors"])
    counts: dict[str, int] = {}
    for s in statuses.values():
        counts[s] = counts.get(s, 0) + 1
    run = {k: part[k] for k in ("date", "commit", "seconds", "stopped_after_minutes")}
    return {
        **entry,
        "tests": list(dict.fromkeys([*entry["tests"], *part["tests"]])),  # the slices' own tests listed too
        "counts": counts,
        "survivors": dict(sorted(survivors.items())),
        "statuses": dict(sorted(statuses.items())),
        "function_hashes": {**old_hashes, **new_hashes},
        "slices": [
            *entry.get("slices", []),
            {**run, "mutants": patterns, "tests": part["tests"], "run": len(part["statuses"])},
        ],
    }


def load_results() -> dict:
    return json.loads(RESULTS.read_text()) if RESULTS.exists() else {}


def _rate(entry: dict) -> tuple[int, int, int]:
    """(detected, run, total): the kill rate is detected / run; mutants not run are not counted killed."""
    c = entry["counts"]
    total = sum(c.values())
    not_run = sum(c.get(k, 0) for k in NOT_RUN)
    detected = sum(c.get(k, 0) for k in DETECTED)
    return detected, total - not_run, total


def render_report(results: dict, equivalent: dict[str, str], accepted: dict[str, str] | None = None) -> str:
    accepted = accepted or {}
    out = [
        "# Testing",
        "",
        "<!-- generated by tools/mutate.py (make mutate) from docs/mutation.json: do not edit -->",
        "",
        "`make test` runs the whole suite (tests/physics without bpy, tests/blender with the real bpy",
        "module). `make mutate` is separate and slow: it mutates the physics core and the",
        "add-on's cache/bake logic with [mutmut](https://mutmut.readthedocs.io)",
        "(`tools/mutate.py`), one module at a time against that module's own test files, and",
        "regenerates this page. A mutant is *killed* when a test fails on it (or it hangs: timeout);",
        "*survived* means every selected test passed; *no tests* means no selected test ran the",
        "mutated function. Goal: at least 90 % killed in every physics module, every survivor",
        "either killed by a new test or listed below as equivalent, with the reason. Real changes",
        "that no test mutmut runs can catch (a size below what any independent value resolves, a",
        "file layout only its own reader sees) are listed as *accepted*, with why; they count as",
        "survived.",
        "",
        "## Kill rate per module",
        "",
        "| module | tests | commit | run (UTC) | minutes | mutants | run | killed | survived | no tests | kill rate "
        "| equivalent | kill rate without equivalent | accepted |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for module in MODULES:
        entry = results.get(module)
        if entry is None:
            names = ", ".join(Path(t).name for t in MODULES[module])
            out.append(f"| `{module}` | {names} | | not run yet | | | | | | | | | | |")
            continue
        detected, ran, total = _rate(entry)
        c = entry["counts"]
        eq = sum(1 for n in entry["survivors"] if n in equivalent)
        acc = sum(1 for n in entry["survivors"] if n in accepted and n not in equivalent)
        rate = f"{100 * detected / ran:.1f} %" if ran else "–"
        rate_eq = f"{100 * detected / (ran - eq):.1f} %" if ran - eq > 0 else "–"
        stopped = f" (stopped at {entry['stopped_after_minutes']} min)" if entry["stopped_after_minutes"] else ""
        slices = entry.get("slices", [])
        commit, date, minutes = entry.get("commit", ""), entry["date"], entry["seconds"] / 60
        for part in slices:  # slices re-ran some functions' mutants later, at their own commit
            commit += f"; {part['run']} re-run at {part['commit']}"
            date += f"; {part['date']}"
            minutes += part["seconds"] / 60
            if part["stopped_after_minutes"]:
                stopped += f" (a slice stopped at {part['stopped_after_minutes']} min)"
        out.append(
            f"| `{module}` | {', '.join(Path(t).name for t in entry['tests'])} | {commit} | "
            f"{date} | "
            f"{minutes:.0f}{stopped} | {total} | {ran} | {detected} | {c.get('survived', 0)} | "
            f"{c.get('no tests', 0)} | {rate} | {eq} | {rate_eq} | {acc} |"
        )
    out += [""] + [f"- `{module}`: {note}." for module, note in NOTES.items()]
    out += ["", "Left out of the mutation runs (each still runs in `make test`), as too slow to repeat per mutant:", ""]
    out += [
        f"- `{module}`: " + ", ".join(f"`{t.split('::')[-1]}`" for t in tests) for module, tests in DESELECT.items()
    ]
    out += [
        "",
        "Modules marked *not run yet* have no recorded run on this machine; run them with",
        "`make mutate MODULES=physics/<module>.py` (or `aurora_addon/cache.py`, `aurora_addon/baking.py`).",
        "",
    ]
    out += ["## Surviving mutants", ""]
    for module in MODULES:
        entry = results.get(module)
        if not entry or not entry["survivors"]:
            continue
        out += [f"### `{module}`", ""]
        for name, diff in entry["survivors"].items():
            status = entry["statuses"][name]
            reason = equivalent.get(name)
            if reason:
                why = f"equivalent: {reason}"
            elif name in accepted:
                why = f"{status}, accepted: {accepted[name]}"
            else:
                why = f"**{status}, not yet killed**"
            out += [
                f"- `{name.split('.', 2)[-1]}` ({why})",
                "",
                "  ```diff",
                *(f"  {ln}" for ln in diff.splitlines()),
                "  ```",
                "",
            ]
    return "\n".join(out).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "modules", nargs="*", help="physics/<name>.py or aurora_addon/<name>.py (default: all, in order of value)"
    )
    ap.add_argument("--minutes-per-module", type=float, default=30.0)
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument(
        "--mutants",
        nargs="+",
        metavar="GLOB",
        help="run only these mutants (mutmut names, globs) of one module and merge them into its recorded run",
    )
    ap.add_argument(
        "--collect-only",
        action="store_true",
        help="re-read the last run of each module from .cache/mutate instead of running mutmut",
    )
    args = ap.parse_args(argv)
    modules = args.modules or list(MODULES)
    unknown = [m for m in modules if m not in MODULES]
    if unknown:
        raise SystemExit(f"modules: {unknown} not in {list(MODULES)}")
    if args.mutants and len(modules) != 1:
        raise SystemExit("--mutants: name exactly one module")
    results = load_results()
    equivalent = tomllib.loads(EQUIVALENT.read_text()) if EQUIVALENT.exists() else {}
    if not args.report_only:
        for module in modules:
            if not (REPO / module).exists():
                print(f"{module}: no such file, skipped")
                continue
            print(f"{module}: mutating against {', '.join(MODULES[module])} ...", flush=True)
            entry = run_module(module, MODULES[module], args.minutes_per_module, args.collect_only, args.mutants)
            if args.mutants:
                base = results.get(module)
                if base is not None and not base.get("function_hashes"):
                    # recorded before hashes were kept: take them from that run's own copy, or
                    # (that copy gone, e.g. on another machine) from the commits it recorded
                    hashes = _function_hashes(SCRATCH / Path(module).stem, module) or recorded_hashes(base)
                    base = {**base, "function_hashes": hashes}
                entry = merge_slice(base, entry, args.mutants)
            results[module] = entry
            RESULTS.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
            detected, ran, total = _rate(entry)
            print(f"{module}: {detected}/{ran} killed of {total} mutants in {entry['seconds']} s", flush=True)
    REPORT.write_text(render_report(results, equivalent.get("equivalent", {}), equivalent.get("accepted", {})))
    print(f"wrote {REPORT.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
