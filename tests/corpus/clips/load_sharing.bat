; load prints one "Defining" line per construct; for a defrule, +j per new join and =j per join shared with an earlier rule
(load "load_sharing.clp")
(reset)
(run)
(exit)
