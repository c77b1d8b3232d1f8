# Command to the three-fingered hand.

uint8 OPEN=0
uint8 CLOSE=1

# header.stamp: time the command was issued.
std_msgs/Header header

# OPEN or CLOSE.
uint8 command

# Maximum grip force per finger, in newtons (0 selects the hand's default; the simulator refuses values
# outside [0, 5], the finger motors' rating).
float64 max_force
