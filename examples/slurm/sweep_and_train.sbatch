#!/bin/bash
# SLURM batch example: a design sweep, then data-parallel training, over MPI (README "Beyond one
# machine"). One MPI rank per node (or per socket), OpenMP threads inside it. The output folders
# (results/, data/) must be on a filesystem every node sees (the home or scratch filesystem).
# Submit from the repository root after scripts/setup: sbatch examples/slurm/sweep_and_train.sbatch
#SBATCH --job-name=surfsup
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=16
#SBATCH --time=04:00:00
#SBATCH --output=logs/surfsup-%j.log
set -euo pipefail
export OMP_NUM_THREADS=$SLURM_CPUS_PER_TASK
# Starts divided over the ranks (start k on rank k mod ranks), each running [sweep] parallel at once.
srun build/surfsup design problems/funnel_sweep.toml
# The dataset's scenes divided over the ranks; rank 0 writes the index.
srun build/surfsup generate problems/datasets/primshapes.toml --workers "$SLURM_CPUS_PER_TASK"
# Global batch = the recipe's batch_size, divided over the ranks; the parameters are those of one
# process with that batch, bit for bit. Resumable: rerun with --resume after a time limit.
srun build/surfsup train problems/training/surfsup-v2.toml --resume
