;; fact_queries: CLIPS's fact-set queries (any-factp, find-fact, find-all-facts, do-for-fact,
;; do-for-all-facts, delayed-do-for-all-facts): ?var:slot reads, template lists, facts asserted,
;; modified and retracted while a query runs, break and return, queries in deffunctions
(deftemplate person (slot name) (slot age) (multislot kids))
(deftemplate pet (slot owner) (slot kind))
(deffacts people
  (person (name ann) (age 31) (kids a b))
  (person (name bob) (age 25))
  (person (name cy) (age 40) (kids c))
  (pet (owner ann) (kind cat))
  (pet (owner cy) (kind dog))
  (pet (owner ann) (kind fish)))
(defrule show
  =>
  (printout t "any: " (any-factp ((?p person)) (> ?p:age 30)) crlf)
  (printout t "none: " (any-factp ((?p person)) (> ?p:age 50)) crlf)
  (printout t "find: " (find-fact ((?p person)) (> ?p:age 30)) crlf)
  (printout t "find none: " (find-fact ((?p person)) (> ?p:age 50)) crlf)
  (printout t "all: " (find-all-facts ((?p person)) (> ?p:age 20)) crlf)
  (printout t "pairs: " (find-all-facts ((?p person) (?q pet)) (eq ?p:name ?q:owner)) crlf)
  (do-for-all-facts ((?p person) (?q pet)) (eq ?p:name ?q:owner)
     (printout t ?p:name " has a " ?q:kind " kids " ?p:kids crlf))
  (printout t "ret " (do-for-fact ((?p person)) TRUE (printout t "first " ?p:name crlf) 7) crlf)
  (printout t "ret2 " (do-for-all-facts ((?p person)) FALSE 7) crlf)
  (printout t "ret3 " (do-for-all-facts ((?p person)) TRUE ?p:age) crlf)
  (do-for-all-facts ((?p person pet)) TRUE (printout t (fact-relation ?p) " " (fact-index ?p) crlf))
  (printout t "len " (length$ (find-all-facts ((?p person)) TRUE)) crlf))
(defrule growth
  (declare (salience -1))
  =>
  (do-for-all-facts ((?p person)) (< ?p:age 35)
     (printout t "aging " ?p:name crlf)
     (assert (person (name (sym-cat ?p:name -jr)) (age 50)))
     (modify ?p (age (+ ?p:age 100))))
  (do-for-all-facts ((?p person)) TRUE (printout t ?p:name " " ?p:age crlf))
  (delayed-do-for-all-facts ((?p person)) (> ?p:age 100) (retract ?p) (printout t "gone" crlf))
  (do-for-all-facts ((?p person)) TRUE (printout t "left " ?p:name " " ?p:age crlf)))
