; focus_modules: a run cut short in the middle of a focus stack, the agenda of every module, the
; stack listed (get-focus-stack, list-focus-stack) and run to the end, an auto-focus rule
(load "focus_modules.clp")
(reset)
(run 2)
(agenda *)
(printout t (get-focus-stack) crlf)
(list-focus-stack)
(run)
(facts)
(list-focus-stack)
(exit)
