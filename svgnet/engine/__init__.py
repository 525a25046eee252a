"""What every task trains with: the loop (loop.py), checkpoints, the device choice and the progress display."""
