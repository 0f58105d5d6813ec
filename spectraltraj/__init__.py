"""spectraltraj: pseudo-spectral trajectory planning on the motion manifold.

Layers (data flows one way; a lower layer never imports a higher one)::

    basis -> kinematics -> interpolation -> ocp (problem, transcription, solve, solution)
                                         -> periodic (harmonic balance, stability, continuation)
                                         -> compare
"""
__version__ = "0.1.0"
