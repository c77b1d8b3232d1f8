# One OPTOTRAK sample of all markers. Array index i refers to marker i of the enclosing
# OptotrakFrame.marker_ids.

# Time the markers were sampled (centre of the sampling interval).
builtin_interfaces/Time stamp

# Marker positions in metres in the frame named by the enclosing header.frame_id.
# An invisible marker's entry holds NaN in every coordinate: never zero, never invented data.
geometry_msgs/Point[] positions

# True where the marker was seen by all three receivers of the camera bar.
bool[] visible
