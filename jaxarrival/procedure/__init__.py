"""From the optimum to a PBN procedure (docs/procedures.md): TF and RF legs between fly-by
waypoints within a cross-track tolerance of the optimum (:mod:`.legs`, :mod:`.fit`), altitude
and speed constraints at the fixes and the procedure re-flown with the same model (:mod:`.fly`,
:mod:`.design`), and its files (:mod:`.export`)."""
