"""One chute run: its policy (when to sample, when steady, when to stop), its files (result,
checkpoints, frames, start states), its record and summary, and its control (signals, locks,
progress). Imports lib.physics only."""
