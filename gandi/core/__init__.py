"""What every layer uses: errors, atomic file writes, random streams, progress lines, plots, statistics."""
