<?xml version="1.0"?>
<!-- The catch show (shows/catch.yaml) as a BehaviorTree.CPP 4 tree, for the
     comparison in docs/SHOWS.md. Not run by skyshow. Every condition and
     action is a C++ node class registered with the factory; the blackboard
     holds the ball, the prediction, the parameters and the misses in a
     row (set by BehaviorTree.CPP 4's own Script nodes). A behaviour tree
     has no states: the game's phases become a sequence ticked at 30 Hz, and
     "what interrupts what" becomes reactive nodes around it. -->
<root BTCPP_format="4" main_tree_to_execute="Catch">
  <BehaviorTree ID="Catch">
    <Repeat num_cycles="-1">
      <ReactiveFallback>
        <!-- A ball in the palm: tip it out. -->
        <Sequence>
          <BallInPalm/>
          <SubTree ID="EmptyHand"/>
        </Sequence>
        <Sequence>
          <!-- Wait (or finish owning a miss) until a ball comes; a ball
               that came in while busy counts too. -->
          <ReactiveFallback>
            <BallIncoming/>
            <HasLateCatch/>
            <Wait/>
          </ReactiveFallback>
          <SubTree ID="CatchAndThrow" _autoremap="true"/>
        </Sequence>
      </ReactiveFallback>
    </Repeat>
  </BehaviorTree>

  <BehaviorTree ID="CatchAndThrow">
    <Fallback>
      <Sequence>
        <!-- From the catch to the throw, a ball behind is a miss. -->
        <ReactiveSequence>
          <Inverter><BallBehind/></Inverter>
          <Sequence>
            <FollowAndGrip lead_s="{finger_lead_s}"/>   <!-- until the catch time or the throw ends -->
            <ReactiveSequence>
              <Inverter><Sequence><MissWhenLost/><BallLost/></Sequence></Inverter>
              <Sequence>
                <Delay delay_msec="250"><AlwaysSuccess/></Delay>   <!-- settle_s: not a parameter here -->
                <Inverter><BallBelowPlane/></Inverter>
                <PlayAnimation name="to_throw"/>
              </Sequence>
            </ReactiveSequence>
          </Sequence>
        </ReactiveSequence>
        <PlayAnimation name="throw" on_start="OnThrow"/>
        <Script code="misses_in_row := 0"/>
        <PlayAnimation name="from_throw"/>
      </Sequence>
      <SubTree ID="OwnTheMiss"/>
    </Fallback>
  </BehaviorTree>

  <BehaviorTree ID="OwnTheMiss">
    <Sequence>
      <OnMissed/>
      <Script code="misses_in_row := misses_in_row + 1"/>
      <Fallback>
        <Sequence>
          <BallBehind/>
          <PlayAnimation name="look_behind"/>
        </Sequence>
        <RandomAnimation names="shrug;head_shake;look_down"/>   <!-- a custom node -->
      </Fallback>
      <!-- An incoming ball interrupts the apology: the outer tree's
           ReactiveFallback restarts only between ticks of this sequence,
           so each animation node must check for it itself. -->
      <Fallback>
        <Sequence>
          <ScriptCondition code="misses_in_row >= 3"/>
          <Script code="misses_in_row := 0"/>
          <PlayAnimation name="dismay" interruptible="true"/>
        </Sequence>
        <Sequence>
          <CatchWasReachable/>
          <PlayAnimation name="apologise" interruptible="true"/>
        </Sequence>
        <PlayAnimation name="encourage" interruptible="true"/>
      </Fallback>
    </Sequence>
  </BehaviorTree>

  <BehaviorTree ID="EmptyHand">
    <Sequence>
      <OnMissed/>
      <Delay delay_msec="600"><AlwaysSuccess/></Delay>
    </Sequence>
  </BehaviorTree>
</root>
