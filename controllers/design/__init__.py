"""Controller designs: `pid`, `lqr`, `shaped` (LQR with an input shaper), `margins` of the
design loop, `discrete` (the linearised model and its discretisation with integral action) and
`defaults` (the default design of each controller, by the name the command lines use)."""
