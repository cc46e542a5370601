# One coordinator instance announcing itself on coalition/leader (every
# failover_lease_s / 5, and at once when its role, term or journal position
# changes). Exactly one instance under a namespace is ROLE_ACTIVE and answers.
std_msgs/Header header
# The term the instance is active in; a standby: the highest term it has seen.
uint32 term
# Takeover order: lower goes first (the instance_rank parameter).
int32 instance_rank
# Answers requests and publishes the node's outputs.
uint8 ROLE_ACTIVE=0
# Follows the active's journal and holds the same state: may take over.
uint8 ROLE_STANDBY=1
# Catching up with the active's journal: may not take over yet.
uint8 ROLE_SYNCING=2
# ROLE_ACTIVE, ROLE_STANDBY or ROLE_SYNCING.
uint8 role
# The last journal record written (active) or applied (standby, syncing).
uint64 journal_seq
# The instance's fully qualified node name (tells instances of one rank apart).
string node_name
