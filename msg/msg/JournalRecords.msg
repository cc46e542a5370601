# Records of the active instance's journal, replicated to its standbys on
# coalition/journal: consecutive records first_seq, first_seq + 1, ... in the
# journal's own JSON line format (docs/failover.md). Live records go out as
# they are made; a standby catching up gets the older ones the same way.
std_msgs/Header header
# The term of the active instance that sent them.
uint32 term
# Sequence number of records[0].
uint64 first_seq
# One journal record (a JSON object) each.
string[] records
