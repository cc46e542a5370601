# The members serving one sub-task.
# Name of the sub-task, as in the request.
string name
# Ids of the members assigned to it (each member serves exactly one sub-task).
string[] robot_ids
# True when these members cover the sub-task's requirement.
bool covered
