"""spectraltraj problem library."""
