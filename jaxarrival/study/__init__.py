"""Studies: many optimisations (aircraft x scenarios x populations x seeds ...), each an
ordinary run directory, on this machine, a Ray cluster or SLURM (docs/howto/studies.md)."""
