"""The reducer: mode sets, the SID of a model and a mode set (objects, first-order terms, modal
stresses), mode-set comparisons, and batch pipelines of reductions."""
