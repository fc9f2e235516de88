"""The HARPS decision core, in layers (each imports only the ones above it):

- :mod:`harps.core.pomdp`: the generic engine (generative models, particle filters, POMCP, the kernel cache);
- :mod:`harps.core.domain`: the robot's model of the HARPS world and its belief update;
- :mod:`harps.core.planning`: deciding: the decision maker, forecasts, the close search, questions offered;
- :mod:`harps.core.sim`: the simulated truth and the simulated human;
- :mod:`harps.core.mission`: the mission loop, its events, the recorder, trials, surveys;
- :mod:`harps.core.studies`: studies, their runner and the benchmark.

:mod:`harps.core.errors` holds the one error root every layer raises from, and
:mod:`harps.core.printable` the one way text from data is made safe for a terminal. Importing the
package or any of these modules has no side effects; never imports Textual.
"""
