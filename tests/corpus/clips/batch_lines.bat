; CLIPS 6.30 in batch mode reads one item per line: what follows a command or construct
; on the line it ends on is dropped, and a form that starts there and goes on is read from
; the next line as it comes.
(printout t 1 crlf) (printout t 2 crlf)
(defrule r => (printout t "fired" crlf))
(reset) (run)
(printout t "after reset, not run" crlf)
(run)
(deffunction a () 1) (deffunction b () 2)
(printout t (a) crlf)
(printout t (b) crlf)
(printout t "x" crlf)   ; a comment
(printout t "y"
 crlf) (printout t "z" crlf)
(printout t "w" crlf) (printout t
 3 crlf)
(printout t "s;(" crlf) (printout t "dropped" crlf)
(printout t 4 crlf) (deftemplate foo
 (slot x))
(printout t 5 crlf)
(exit)
