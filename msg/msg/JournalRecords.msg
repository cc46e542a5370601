# Records of the active instance's journal, replicated to its standbys on
# coalition/journal, in the journal's own JSON line format (each carries its
# sequence number; docs/failover.md). Live records go out as they are made; a
# standby catching up gets the older ones the same way.
std_msgs/Header header
# The term of the active instance that sent them.
uint32 term
# The journal record that records[0] directly follows (0: the journal's start).
uint64 after_seq
# One journal record (a JSON object) each.
string[] records
