; A file that defines a rule and a deffacts twice: CLIPS shows the first (as the network was
; then) and warns of the second, which replaces it.
(load "redefine_in_file.clp")
(reset)
(facts)
(run)
(exit)
