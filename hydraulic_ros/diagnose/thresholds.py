"""Every number the verdict decides with, in one place (the rules that use them: :mod:`.verdict`).

The significance and whiteness figures are judged against each channel's noise as estimated from
the recording itself (:mod:`.noise`), never against an assumed white-noise level.
"""
from __future__ import annotations

SIGNIFICANT_GAIN = 100.0
"""Held-out chi-square gain that is not chance (44 clean recordings: at most 59; the weakest real
effect of the shared and generator sets about 300)."""
MISMATCH_RATIO = 2.5
"""Block ratio of a baseline channel that is a mismatch even if no candidate gains."""
EXPLAINED_RATIO = 2.5
"""Block ratio a channel may keep once an effect explains the recording."""
MAX_INPUT_XCORR = 0.3
"""Largest correlation of the residual's block means with the command's that an explanation may leave
(judged in channels whose block ratio is above 1)."""
TIE = 0.1
"""Candidates whose held-out gains differ by less than this share of the best are a tie."""
MIN_EFFECT_SIZE = 1.0
"""A named effect moves the held-out prediction by at least the block-mean scatter of a white sensor of
the channel's noise level (``level / sqrt(50)``: :meth:`.evaluation.Evaluator.effect_size`)."""
MISMATCH_WINDOW_RATIO = 4.0
"""Block ratio of one validation window that marks it as a mismatch window in the report."""
