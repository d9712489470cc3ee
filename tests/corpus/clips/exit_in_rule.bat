; exit_in_rule: see exit_in_rule.clp; nothing after the exit runs, statistics included
(load "exit_in_rule.clp")
(watch statistics)
(watch rules)
(reset)
(assert (more))
(run)
(printout t "after" crlf)
