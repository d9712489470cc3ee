; Without `watch compilations`, CLIPS shows a mark per construct as it loads a file (+ module,
; % template, $ deffacts, : global, ! function, * rule) and ends the line, an empty file too;
; a printout's logical name may be computed (a global holding t or nil).
(unwatch compilations)
(load "load_marks.clp")
(load "load_marks_empty.clp")
(reset)
(run)
(bind ?*out* nil)
(reset)
(run)
(exit)
