# The paper's route (§4.4, Appendix A): PI-MOESP-type subspace identification with past-input
# instruments; its A is unstable on the paper's flow, so this recipe reflects the unstable poles
# (ident.stabilize=reflect), as dynobs did before ident.method=markov. See dynobs.ident.subspace.
method: subspace
instruments: past_inputs
stabilize: reflect
