# The default identification (dynobs.ident.methods.identify_markov): least-squares Markov parameters
# of the causal Wiener filter from s to Y, past horizon by the final prediction error, a realization
# with rho(A) < 1 by construction, and C corrected along C~ so that A~_w (4.8) is stable.
method: markov
