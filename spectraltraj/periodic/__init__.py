"""spectraltraj.periodic"""
