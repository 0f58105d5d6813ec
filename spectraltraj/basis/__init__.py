"""spectraltraj.basis"""
