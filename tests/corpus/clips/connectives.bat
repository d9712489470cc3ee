; connective constraints & | ~ on literals and variables, inside ordered and template patterns
(deftemplate p (slot name) (slot color) (slot size))
(deffacts d
   (p (name a) (color red) (size 1))
   (p (name b) (color green) (size 2))
   (p (name c) (color blue) (size 3))
   (p (name d) (color red) (size 3)))
(defrule or-lit (p (name ?n) (color red|blue)) => (printout t "red|blue: " ?n crlf))
(defrule not-lit (p (name ?n) (color ~red)) => (printout t "~red: " ?n crlf))
(defrule not-two (p (name ?n) (color ~red&~green)) => (printout t "~red&~green: " ?n crlf))
(defrule bind-or (p (name ?n) (color ?c&red|green)) => (printout t "?c&red|green: " ?n " " ?c crlf))
(defrule diff-var
   (p (name ?n1) (color ?c))
   (p (name ?n2&~?n1) (color ?c))
   =>
   (printout t "same color, different name: " ?n1 " " ?n2 crlf))
(defrule or-var
   (p (name ?n1) (size ?s))
   (p (name ?n2&~?n1) (size ?t&?s|1))
   (test (< (str-compare ?n1 ?n2) 0))
   =>
   (printout t "size equal or 1: " ?n1 " " ?n2 crlf))
(defrule ordered (v ?x&~0&~1) => (printout t "v not 0/1: " ?x crlf))
(reset)
(assert (v 0) (v 1) (v 2) (v abc))
(run)
(exit)
