"""spectraltraj.compare"""
