"""spectraltraj.interpolation"""
