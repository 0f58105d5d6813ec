"""spectraltraj.kinematics"""
