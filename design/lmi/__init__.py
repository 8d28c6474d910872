"""Lyapunov LMIs (cvxpy + Clarabel) that certify the designs: i.i.d. and coupled (Gilbert-
Elliott).
"""
