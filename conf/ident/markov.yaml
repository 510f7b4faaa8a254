# The default identification (dynobs.ident.methods.identify_markov): least-squares Markov parameters
# of the causal Wiener filter from the inputs to Y, past horizon by the Hannan-Quinn criterion
# (ident.horizon_criterion; fpe over-fits under sensor noise), a realization with rho(A) < 1 by
# construction, and C corrected along C~ so that A~_w (4.8) is stable. Any number of inputs. White sensor
# noise is taken out of the fit where the sensor's reconstruction from Y leaves a white residual
# (ident.noise_model: auto | white | none; dynobs.ident.noise).
method: markov
