#!/usr/bin/env bash
# SLURM batch template for parsw. Copy it, adjust the #SBATCH lines and the module names to your
# cluster, then, from any folder:   sbatch /path/to/parsw/launch/slurm.sbatch CASE [parsw run args]
# CASE and --out are relative to the folder sbatch was called from (default case: the checkout's
# cases/dambreak_2d.toml; default output: runs/<case>-<job id> there).
# The first run on a machine sets up .venv (mpi4py and h5py built against the loaded MPI/HDF5);
# do that once on a login node with the same modules:  module load ...; launch/bootstrap
# Settings (environment variables, exported before sbatch or set below):
#   PARSW_ROOT       the checkout (default: found from this script's path, else from the folder
#                    sbatch was called from: SLURM runs a copy of the script from its spool)
#   PARSW_LAUNCHER   srun or mpirun (default: srun where it is on PATH, else mpirun)
#   PARSW_SRUN_MPI   srun's --mpi plugin (pmix, pmi2, ...; default: none given, srun's own)
#   PARSW_WARM       1 (default): one rank runs the case for one step first, so the kernels are
#                    compiled into the cache once, not by every rank at start-up; 0: not
# The job asks for SIGTERM 120 s before its time limit (--signal=B:TERM@120, to this script,
# which passes it on to the ranks): parsw finishes its step, writes a checkpoint
# (output.checkpoint_on_signal) and exits; restart with --restart OUT/checkpoints/<file>.
#SBATCH --job-name=parsw
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=parsw-%j.log
set -euo pipefail

# module load openmpi hdf5/parallel python/3.11     # <- your cluster's modules

is_root() { [[ -n ${1:-} && -f $1/launch/bootstrap && -f $1/pyproject.toml ]]; }
here="${SLURM_SUBMIT_DIR:-$(pwd)}"
root="${PARSW_ROOT:-}"
if [[ -z $root ]]; then
    mine="$(cd -P -- "$(dirname -- "${BASH_SOURCE[0]}")/.." 2>/dev/null && pwd || true)"
    for candidate in "$mine" "$here" "$(pwd)"; do
        if is_root "$candidate"; then root=$candidate; break; fi
    done
fi
if ! is_root "$root"; then
    echo "slurm.sbatch: no parsw checkout found (tried PARSW_ROOT, the script's folder and" \
         "$here); set PARSW_ROOT=/path/to/parsw" >&2
    exit 2
fi
cd "$here"
case_file="${1:-$root/cases/dambreak_2d.toml}"
shift || true
launcher="${PARSW_LAUNCHER:-}"
if [[ -z $launcher ]]; then
    if command -v srun >/dev/null 2>&1; then launcher=srun; else launcher=mpirun; fi
fi
case "$launcher" in
srun)
    all=(srun)
    [[ -n ${PARSW_SRUN_MPI:-} ]] && all+=("--mpi=$PARSW_SRUN_MPI")
    one=("${all[@]}" --nodes=1 --ntasks=1)
    ;;
mpirun)
    all=(mpirun)
    [[ -n ${SLURM_NTASKS:-} ]] && all+=(-n "$SLURM_NTASKS")
    one=(mpirun -n 1)
    ;;
*)
    echo "slurm.sbatch: PARSW_LAUNCHER is '$launcher'; expected srun or mpirun" >&2
    exit 2
    ;;
esac

. "$root/launch/bootstrap"             # uses the MPI on PATH as it is; sets up only what is missing
export PARSW_PROGRESS=plain            # log file: plain progress lines
export NUMBA_NUM_THREADS=1             # one core per rank
out="runs/$(basename "$case_file" .toml)-${SLURM_JOB_ID:-$$}"

if [[ ${PARSW_WARM:-1} != 0 ]]; then
    # one process compiles the kernels the case uses into the cache (.venv/numba-cache) that
    # every rank then loads; its output is thrown away
    warm="$(mktemp -d "${TMPDIR:-/tmp}/parsw-warm.XXXXXX")"
    echo "+ ${one[*]} python -m parsw run $case_file (one step: the kernel cache)" >&2
    "${one[@]}" python -m parsw run "$case_file" --out "$warm/out" --set run.max_steps=1 \
        --set output.checkpoint_on_signal=false >"$warm/log" 2>&1 \
        || { echo "slurm.sbatch: the warm-up run failed (its log below); the run goes on" >&2
             tail -n 20 "$warm/log" >&2; }
    rm -rf "$warm"
fi

# a restart: add  --restart "$out/checkpoints/ckpt_<step>.h5"  (same case, any rank count)
cmd=("${all[@]}" python -m parsw run "$case_file")
[[ " $* " == *" --out "* || " $* " == *" --out="* ]] || cmd+=(--out "$out")   # unless given
cmd+=("$@")
echo "+ ${cmd[*]}" >&2
# the launcher runs in the background so that this script takes SLURM's SIGTERM at once and
# passes it on (srun and mpirun forward it to every rank)
"${cmd[@]}" &
pid=$!
pass_on() {
    echo "slurm.sbatch: SIGTERM: passed on to the ranks (checkpoint, then exit)" >&2
    kill -TERM "$pid" 2>/dev/null || true
}
trap pass_on TERM
rc=0
wait "$pid" || rc=$?
while kill -0 "$pid" 2>/dev/null; do          # a wait cut short by the signal: wait again
    rc=0
    wait "$pid" || rc=$?
done
exit "$rc"
