"""The generic POMDP engine: generative models, particle beliefs and filters, POMCP, episodes.

It knows nothing of HARPS: a problem plugs in through :class:`~harps.core.pomdp.generative.GenerativeModel`
and its compiled functions. :mod:`~harps.core.pomdp.problems` holds the validation problems.
"""
