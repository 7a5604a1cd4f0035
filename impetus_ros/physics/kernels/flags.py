"""What a contact tells the step about itself, and how a particle's contact count is packed."""

import warp as wp

# A release (of an overlap no approach explains) ends once the spring holds less than this
# fraction of v_cap's speed, so what it gives back after adds under 1%.
RELEASE_END = 0.03
# ncontact holds a particle's contact count from the last step and, in RELEASE_BIT, whether it is
# being released: one gather per neighbour instead of two
RELEASE_BIT = wp.constant(1 << 30)
COUNT_MASK = wp.constant((1 << 30) - 1)
DEEP = wp.constant(1)  # past what any impact can make: release at the speed cap
HELD = wp.constant(2)  # the spring alone still stores more than v_cap's energy
