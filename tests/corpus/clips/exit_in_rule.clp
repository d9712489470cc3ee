;; exit_in_rule: (exit) in a deffunction's loop called by a rule ends everything at once
(deffunction countdown (?n)
   (while TRUE do
      (printout t "n = " ?n crlf)
      (if (= ?n 0) then (exit))
      (bind ?n (- ?n 1))))
(defrule c (more) => (printout t "c" crlf) (countdown 2) (printout t "not printed" crlf))
(defrule d (declare (salience -1)) (more) => (printout t "d" crlf))
