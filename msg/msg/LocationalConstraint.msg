# A locational constraint between sensing kind `sensor` and actuating kind `actuator`.
# SAME: the members carrying both must by themselves supply both requirements.
uint8 SAME=0
# DIFFERENT: two disjoint groups of members supply the two requirements.
uint8 DIFFERENT=1
# Index of the sensing kind (0-based, < r).
uint32 sensor
# Index of the actuating kind (0-based, < d).
uint32 actuator
# SAME or DIFFERENT.
uint8 relation
