# @package compare.estimators.observer
# The identified dynamic observer of §4 (Eq. 4.3) from the single sensor s; ident.* as for the observer task.
kind: observer
layout: s
