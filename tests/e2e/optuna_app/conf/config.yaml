# the toy app's parameters: x and y its quadratic's, the others only recorded
x: 0.0
y: 0.0
lr: 0.01
n: 0
r: 0
rf: 0.0
c: a
s: 1
li: [0, 0]
sleep: 0.0        # seconds each job sleeps
block_at: -1      # the job number that writes "blocked" and sleeps until killed (-1: none)
rendezvous: null  # a directory: each job records its pid there, then waits until `peers` pids are there
peers: 2
outcomes: []      # job num -> outcomes[num % len]: ok | raise | nan | inf | none | text (empty: all ok)
