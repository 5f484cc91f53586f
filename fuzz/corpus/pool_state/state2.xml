<ActionPool format="1" resource="base" nextTask="2" nextAction="4" nextRun="1" paused="0" robotPaused="0" tAve="5" tAveRuns="0" rng="1" selections="6">
  <Stat file="LookTogether.xml" mean="3" variance="1" runs="0" chosen="1"/>
  <Stat file="LookWhileFree.xml" mean="3" variance="1" runs="0" chosen="1"/>
  <Stat file="LookSometime.xml" mean="0" variance="0" runs="0" chosen="1"/>
  <Seen sender="apctl-6277" id="701038615126457232"/>
  <Seen sender="pool/ptu" id="4942251068977714847"/>
  <Seen sender="pool/ptu" id="4942251068977714849"/>
  <Seen sender="pool/ptu" id="4942251068977714850"/>
  <Seen sender="pool/ptu" id="4942251068977714852"/>
  <Ended task="1" outcome="completed" failed="0"/>
</ActionPool>
