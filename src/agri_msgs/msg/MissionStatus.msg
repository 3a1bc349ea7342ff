# Mission progress of one drone.
uint8 PHASE_IDLE=0
uint8 PHASE_TAKEOFF=1
uint8 PHASE_TRANSIT=2
uint8 PHASE_SPRAY=3
uint8 PHASE_TURN=4
uint8 PHASE_RETURN=5
uint8 PHASE_LANDING=6
uint8 PHASE_LANDED=7
uint8 PHASE_HOLD=8
uint8 PHASE_FAULT=9
std_msgs/Header header
uint32 drone_id
uint8 phase
float32 progress_pct         # 0..100, share of the reference trajectory's duration flown
string detail                # human-readable reason (e.g. why holding)
