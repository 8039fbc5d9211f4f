"""Measured test data: what a lab's rig recorded, evaluated like rths's own simulations.

* :mod:`rths.measured.files`: readers (CSV / text with a header block, MAT v5, Parquet), the
  column mapping, units and sample rate;
* :mod:`rths.measured.evaluate`: J1-J9 and the absolute tracking error of a test, written as the
  indicator table of a simulation (``rths evaluate``);
* :mod:`rths.measured.validation`: a measured command replayed through a configured plant
  (``rths replay``);
* :mod:`rths.measured.damper_fit`: Bouc-Wen MR-damper parameters from displacement-force tests
  (``rths fit-damper``).

The identification study from an input-output file (``identification: {data: ...}``) is
:mod:`rths.identification.measured`: identification reads measured files, measured data never
imports identification.
"""
