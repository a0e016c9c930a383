#!/usr/bin/env bash
# SLURM batch template for parsw. Copy it, adjust the #SBATCH lines and the module names to your
# cluster, then:   sbatch launch/slurm.sbatch cases/dambreak_2d.toml [extra parsw run args]
# The first run on a machine sets up .venv (mpi4py and h5py built against the loaded MPI/HDF5);
# do that once on a login node with the same modules:  module load ...; launch/bootstrap
#SBATCH --job-name=parsw
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=parsw-%j.log
set -euo pipefail

# module load openmpi hdf5/parallel python/3.11     # <- your cluster's modules

root="${SLURM_SUBMIT_DIR:-$(pwd)}"
cd "$root"
case_file="${1:-cases/dambreak_2d.toml}"
shift || true
. launch/bootstrap                     # uses the MPI on PATH as it is; sets up only what is missing
export PARSW_PROGRESS=plain            # log file: plain progress lines
export NUMBA_NUM_THREADS=1             # one core per rank
out="runs/$(basename "$case_file" .toml)-$SLURM_JOB_ID"
# a restart: add  --restart "$out/checkpoints/ckpt_<step>.h5"  (same case, any rank count)
srun --mpi=pmix python -m parsw run "$case_file" --out "$out" "$@"
