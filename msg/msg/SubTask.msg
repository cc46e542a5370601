# One sub-task of a task request.
# Name of the sub-task (free text, echoed in the assignment).
string name
# Sensing requirement vector (length r of the fleet, non-negative).
float64[] sensing
# Actuating requirement vector (length d of the fleet, non-negative).
float64[] actuating
