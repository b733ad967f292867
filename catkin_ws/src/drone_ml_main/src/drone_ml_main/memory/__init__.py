"""Target memory (thesis 4.2, 5.1.1): the buffer_matrix / targ_LOC allocation and the reached flags behind the
state_cam message.
"""
