"""Metric sets of a closed-loop run: basic and heading (``basic``), path following
(``path``), berthing (``berthing``).
"""
