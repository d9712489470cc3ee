;; switch: the tested expression once, cases in order (eq), the default, and as a value.
(deffunction kind (?x)
  (switch ?x
    (case 1 then one)
    (case (+ 1 1) then two)
    (case red then (printout t "  (red seen)" crlf) colour)
    (default other)))
(deffunction no-default (?x)
  (switch ?x (case a then (printout t "  a!" crlf))))
(defglobal ?*calls* = 0)
(deffunction counted (?x) (bind ?*calls* (+ ?*calls* 1)) ?x)
(defrule classify
  (item ?x)
  =>
  (printout t ?x " is " (kind ?x) crlf)
  (switch (counted ?x)
    (case 2 then (printout t "  two, in a rule" crlf))
    (case 2.0 then (printout t "  2.0 is not eq 2" crlf))
    (default (printout t "  not two" crlf))))
