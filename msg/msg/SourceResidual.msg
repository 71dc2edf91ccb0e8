# How one source fitted into a NavFix.

# SourceDef.name of the source.
string source_id
# Whether the solver used this source for the fix.
bool used
# Residual before and after the fit, metres (c times the time residual).
float64 prefit_residual_m
float64 postfit_residual_m
# Post-fit residual divided by its one-sigma uncertainty.
float64 normalized_residual
# Pulses of this source in the solver's window.
uint32 pulses_in_window
# Gravitational light delay (Shapiro delay of the Sun and, with the planets
# model, the planets) applied to this source at the fix's event,
# microseconds; 0 in flat spacetime.
float64 delay_us
# Whether the source is heard: VISIBLE (heard, used or excluded), OCCULTED
# (silent as predicted: below the elevation mask, behind a body, near the
# Sun; no warning) or MISSING (silent though predicted visible).
uint8 VISIBLE=0
uint8 OCCULTED=1
uint8 MISSING=2
uint8 visibility
