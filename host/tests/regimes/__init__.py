"""Stability where methods fail (issue #9 §4): one test module per failure regime.

Each module builds records of one regime with known truth (:mod:`imulog.simnoise`), runs the
whole ``imulog analyze`` document (:func:`imulog.cmd_analyze.analyze_report`: OADEV with its
intervals, the noise fit with its intervals, the validity checks) and the export, and asserts
with :mod:`regimes.judge` that each method stays within its stated error or says it cannot answer.
"""
