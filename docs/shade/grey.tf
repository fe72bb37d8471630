# grey ramp, opaque: a MIP shows the maximum value as brightness
0 1
255 1
0 0 0 0
255 1 1 1
