// The catch show (shows/catch.yaml) as an XState v5 machine, for the
// comparison in docs/SHOWS.md. Not run by skyshow: guards and actions would
// be TypeScript functions supplied to `setup({ guards, actions, delays })`.
import { assign, setup } from "xstate";

export const catchMachine = setup({
  guards: {
    hasLateCatch: ({ context }) => context.hasCatch && context.timeToCatchS > 0.1,
    ballInPalm: ({ context }) =>
      !context.hasCatch && context.ballSeen && context.ball.x < 0.9 && context.ball.z > context.planeZ - 0.3,
    missWhenLost: ({ context }) => context.params.missWhenLost,
    lostAfterSettle: ({ context }) => context.params.missWhenLost && context.ballLost,
    belowPlane: ({ context }) => context.ballBelowPlane,
    behind: ({ context }) => context.ballBehind,
    catchWasReachable: ({ context }) => context.catchWasReachable,
    thirdMissInARow: ({ context }) => context.missesInRow >= 3,
  },
  actions: {
    countMiss: assign({ missesInRow: ({ context }) => context.missesInRow + 1 }),
    resetMisses: assign({ missesInRow: 0 }),
  },
  delays: {
    // XState has no "relative to the predicted catch": a delay is computed
    // from the prediction when the state is entered, and goes stale if the
    // prediction moves.
    untilCatch: ({ context }) => Math.max(0, context.catchAtMs - Date.now()),
    settle: ({ context }) => context.params.settleS * 1000,
  },
}).createMachine({
  id: "catch",
  initial: "ready",
  context: { missesInRow: 0 },
  states: {
    ready: {
      initial: "wait",
      on: { BALL_INCOMING: "#catch.holding.catch" },
      states: {
        wait: {
          entry: "onWait",
          always: [
            { guard: "hasLateCatch", target: "#catch.holding.catch" },
            { guard: "ballInPalm", target: "#catch.emptyHand" },
          ],
        },
        missing: {
          entry: ["onMissed", "countMiss"],
          initial: "missed",
          on: {
            ANIMATION_DONE: [
              { guard: "thirdMissInARow", target: "owningIt.dismayed", actions: "resetMisses" },
              { guard: "catchWasReachable", target: "owningIt.apologise" },
              { target: "owningIt.encourage" },
            ],
          },
          states: {
            missed: { entry: "playOneOfShrugHeadShakeLookDown" },
            missedBehind: { entry: "playLookBehind" },
          },
        },
        owningIt: {
          entry: "palmUp",
          on: { ANIMATION_DONE: "wait" },
          states: {
            apologise: { entry: "playApologise" },
            encourage: { entry: "playEncourage" },
            dismayed: { entry: "playDismay" },
          },
        },
      },
    },
    holding: {
      on: { BALL_BEHIND: "#catch.ready.missing.missedBehind" },
      states: {
        catch: {
          id: "catch",
          entry: "onCatch",
          exit: "onCatchEnd",
          // `tick: catch_tick`: an invoked callback actor ticking at 30 Hz.
          invoke: { src: "catchTick" },
          after: { untilCatch: "afterTheCatch.settle" },
          on: { THROW_ENDED: "afterTheCatch.settle" },
        },
        afterTheCatch: {
          on: {
            BALL_LOST: { guard: "missWhenLost", target: "#catch.ready.missing.missed" },
          },
          states: {
            settle: {
              after: {
                settle: [
                  { guard: "lostAfterSettle", target: "#catch.ready.missing.missed" },
                  { guard: "belowPlane", target: "#catch.ready.missing.missed" },
                  { guard: "behind", target: "#catch.ready.missing.missedBehind" },
                  { target: "toThrow" },
                ],
              },
            },
            toThrow: {
              entry: ["onToThrow", "playToThrow"],
              on: {
                BALL_BELOW_PLANE: "#catch.ready.missing.missed",
                ANIMATION_DONE: "#catch.throw",
              },
            },
          },
        },
      },
    },
    throw: { entry: ["onThrow", "resetMisses"], on: { ANIMATION_DONE: "back" } },
    back: { entry: "playFromThrow", on: { ANIMATION_DONE: "ready.wait" } },
    emptyHand: { entry: "onMissed", after: { 600: "ready.wait" } },
  },
});
