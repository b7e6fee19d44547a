"""Named people: the population of issue 10's example, for scripts, the bench and tests."""

from __future__ import annotations

from studio.design.design import Person

#: A 5th-percentile woman, left-handed; a 50th- and a 95th-percentile man, right-handed;
#: equal shares. Their bodies: ``studio.sim.scene.body_of``.
EXAMPLE_PEOPLE = (
    Person("5th-percentile woman, left-handed", arm="left", sex="female", percentile=5),
    Person("50th-percentile man", sex="male", percentile=50),
    Person("95th-percentile man", sex="male", percentile=95),
)
