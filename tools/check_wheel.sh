#!/usr/bin/env bash
# dynobs installed from its wheel works without the source tree.
#
#   tools/check_wheel.sh            # with the editable install's python on PATH (an activated venv)
#
# 1. the reference: a GL observer run with the editable install, from an empty folder (while
#    the wheel is built and installed);
# 2. python -m build (sdist, then the wheel from it) into a temporary folder; the wheel holds
#    every yaml of conf/ and sweeps/;
# 3. a fresh virtual environment OUTSIDE the source tree, pip install dist/dynobs-*.whl;
# 4. from an empty folder, with that environment: `dynobs --help` lists the config groups,
#    the same GL run gives the same FIT_E bit for bit, a two-job GL sweep aggregates
#    (summary.csv), and the runs record the package's version and no git commit.
# Everything is written under one temporary folder, removed at the end (kept on failure:
# its path is printed). About 2 minutes on 2 cores.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONUNBUFFERED=1
work=$(mktemp -d)
case "$work/" in "$root"/*) echo "check_wheel: the temporary folder $work is inside the source tree" >&2; exit 1;; esac
trap 'echo "check_wheel: FAILED; its files are in $work" >&2' ERR
start=$(date +%s)
gl=(solver=ginzburg_landau progress=false hydra.run.dir=run)
reference=

fail() {
  echo "check_wheel: FAILED: $*; its files are in $work" >&2
  [[ -z "$reference" ]] || kill "$reference" 2> /dev/null || true
  exit 1
}

# FIT_E of a run directory, exactly (float.hex)
fit_hex() { python3 -c 'import json,sys; print(float(json.load(open(sys.argv[1]))["fit_energy"]).hex())' "$1/metrics.json"; }

echo "== check_wheel [$(( $(date +%s) - start )) s]: reference GL run with the editable install ($(command -v python)), in the background"
mkdir "$work/editable"
(cd "$work/editable" && python -m dynobs.run "${gl[@]}" > run.out 2>&1) &
reference=$!

echo "== check_wheel [$(( $(date +%s) - start )) s]: python -m build"
python -m build --outdir "$work/dist" "$root" > "$work/build.log" 2>&1 || { tail -30 "$work/build.log"; fail "the build failed"; }
wheel=$(ls "$work"/dist/dynobs-*.whl)
python3 - "$wheel" "$root" <<'EOF' || fail "the wheel's configs differ from conf/ and sweeps/ (missing, extra) above"
import pathlib, sys, zipfile
wheel, root = sys.argv[1], pathlib.Path(sys.argv[2])
inside = {n.removeprefix("dynobs/conf/") for n in zipfile.ZipFile(wheel).namelist()
          if n.startswith("dynobs/conf/") and n.endswith(".yaml")}
conf = {p.relative_to(root / "conf").as_posix() for p in (root / "conf").rglob("*.yaml")}
source = {c for c in conf if not c.startswith("sweep/")} | {f"sweep/{p.name}" for p in (root / "sweeps").glob("*.yaml")}
if inside != source:
    print(sorted(source - inside), sorted(inside - source), file=sys.stderr)
    sys.exit(1)
EOF

echo "== check_wheel [$(( $(date +%s) - start )) s]: fresh venv outside the source tree, pip install $(basename "$wheel")"
python3 -m venv "$work/venv"
# --no-compile: byte-compiling numpy, scipy, pyarrow, ... would take most of this step's time
"$work/venv/bin/python" -m pip install -q --no-compile "$wheel" 2>&1 | { grep -v "^WARNING: Location" || true; }
mkdir "$work/empty" && cd "$work/empty"
export PATH="$work/venv/bin:$PATH"
[[ $(command -v dynobs) == "$work/venv/bin/dynobs" ]] || fail "dynobs is not the wheel's console script"
where=$(python -c 'import dynobs, importlib.resources as r; print(dynobs.__file__, r.files("dynobs.conf"))')
case "$where" in *"$root"*) fail "the wheel's python imports dynobs from the source tree: $where";; esac

wait "$reference" || { tail -20 "$work/editable/run.out"; reference=; fail "the editable GL run failed"; }
reference=
ref=$(fit_hex "$work/editable/run")

echo "== check_wheel [$(( $(date +%s) - start )) s]: dynobs --help"
dynobs --help > help.txt 2>&1 || { cat help.txt; fail "dynobs --help failed"; }
for group in solver experiment sweep ident pod control; do
  grep -q "^$group: " help.txt || { cat help.txt; fail "dynobs --help does not list the group '$group'"; }
done
if grep -q "^schema" help.txt; then fail "dynobs --help lists the internal schema groups"; fi
grep -qE "^  pod.k=90 +modes kept" help.txt || fail "dynobs --help does not describe pod.k"

echo "== check_wheel [$(( $(date +%s) - start )) s]: GL observer run"
dynobs "${gl[@]}" > run.out 2>&1 || { tail -20 run.out; fail "the GL run failed"; }
got=$(fit_hex run)
[[ "$got" == "$ref" ]] || fail "FIT_E differs: wheel $got, editable $ref"
python - <<'EOF' || fail "the wheel's run does not record its version (or records a git commit)"
import json
import dynobs
for name in ("metrics.json", "row.json"):
    d = json.load(open(f"run/{name}"))
    assert d["dynobs_version"] == dynobs.__version__, (name, d.get("dynobs_version"))
    assert "git_commit" not in d, (name, d["git_commit"])
EOF

echo "== check_wheel [$(( $(date +%s) - start )) s]: two-job GL sweep"
dynobs -m +sweep=fig10_k solver=ginzburg_landau pod.k=8,10 ident.section=0 progress=false \
  hydra.sweep.dir=sweep > sweep.out 2>&1 || { tail -20 sweep.out; fail "the GL sweep failed"; }
[[ -s sweep/summary.csv ]] || { tail -20 sweep.out; fail "the sweep did not aggregate: no sweep/summary.csv"; }
jobs=$(python -c 'import pandas as pd; print(int(pd.read_csv("sweep/summary.csv")["n_ok"].sum()))')
[[ "$jobs" == 2 ]] || fail "the sweep's summary.csv counts $jobs finished jobs, expected 2"

trap - ERR
rm -rf "$work"
echo "check_wheel: ok (FIT_E $(python3 -c "print(float.fromhex('$got'))") bitwise equal to the editable install's;" \
  "sweep aggregated ($jobs jobs); $(( $(date +%s) - start )) s)"
